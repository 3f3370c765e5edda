"""Drive the robot stand-in and the deployment on vcan0: one ``scape-emulate`` process (the C++
stand-in) for the whole suite (reset and faults over its stdin), the deployment in this process
through scape.cli.deploy.main."""
from __future__ import annotations

import contextlib
import io
import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

IN_VM = os.environ.get("SCAPE_HIL_IN_VM") == "1"
IFACE = "vcan0"
# In the VM the motor map tests/hil/motors_vm.yaml (its loop rate, sensor board rate and timeouts),
# on a kernel with vcan the robot's own hardware/nufingers/motors.yaml.
MOTORS = str(Path(__file__).with_name("motors_vm.yaml")) if IN_VM else None
# The emulated CPU is several times slower: scheduling allowances in the VM are this many times larger.
SLOW = 4.0 if IN_VM else 1.0
# The deployments' policy clock (scape-deploy --policy-clock): sensor, the robot stand-in's simulated
# time. SCAPE_HIL_POLICY_CLOCK=wall paces it by real time; SCAPE_HIL_PHYSICS_DT sets the stand-in's
# physics step (default 0.002 s, the env's; in the VM 0.005 s: mj_step is the emulated CPU's
# slowest part), SCAPE_HIL_POLL its bus poll while waiting (in the VM 0.5 ms: each wake-up is dear).
POLICY_CLOCK = os.environ.get("SCAPE_HIL_POLICY_CLOCK", "sensor")
PHYSICS_DT = os.environ.get("SCAPE_HIL_PHYSICS_DT", "0.005" if IN_VM else "0.002")
POLL = os.environ.get("SCAPE_HIL_POLL", "0.0005" if IN_VM else "0.00005")


def _rate() -> float:
    from scape.can.motor_config import load_motor_config

    return load_motor_config(MOTORS).loop.rate_hz


RATE_HZ = _rate()


def _python(module: str, *args: str) -> list[str]:
    # Import scape as installed (or from PYTHONPATH), never from the source tree in the cwd:
    # -P where Python has it (3.11+), else isolated mode.
    safe_path = "-P" if sys.version_info >= (3, 11) else "-I"
    return [sys.executable, safe_path, "-m", module, *args]


def runs_here() -> bool:
    """The HIL cases run in this process (in the VM, or on a kernel with vcan0)."""
    if IN_VM:
        return True
    from scape import _core

    return _core.socketcan_available() and Path("/sys/class/net", IFACE).exists()


class EmulatorServer:
    """``scape-emulate --control stdin``: started once, reset before every case."""

    def __init__(self, motors: str | None = MOTORS):
        args = ["--can", IFACE, "--sensor-rate", str(RATE_HZ), "--control", "stdin", "--physics-dt", PHYSICS_DT,
                "--poll-interval", POLL]
        if motors:
            args += ["--motors", motors]
        self.proc = subprocess.Popen(_python("scape.cli.emulate", *args), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.ready = False

    def _line(self, timeout: float) -> str:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            raise RuntimeError(f"the emulator did not answer within {timeout:.0f} s")
        return self.proc.stdout.readline()

    def wait_ready(self, timeout: float = 300.0) -> None:
        if self.ready:
            return
        line = self._line(timeout)
        if "NuFingers on" not in line:
            self.proc.kill()
            raise RuntimeError(f"emulator did not start: {line}{self.proc.stdout.read()}")
        self.ready = True

    def command(self, text: str, timeout: float = 60.0) -> dict:
        self.wait_ready()
        if self.proc.poll() is not None:
            raise RuntimeError(f"the emulator exited ({self.proc.returncode}): {self.proc.stdout.read()}")
        self.proc.stdin.write(text + "\n")
        self.proc.stdin.flush()
        while True:
            line = self._line(timeout)
            if not line:
                raise RuntimeError("the emulator closed its output")
            if line.startswith("scape-emulate: ok "):
                return json.loads(line[len("scape-emulate: ok "):])
            if line.startswith("scape-emulate: error"):
                raise ValueError(line.strip())

    def reset(self, *faults: str) -> dict:
        return self.command("reset " + " ".join(faults))

    def status(self) -> dict:
        return self.command("status")

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=20)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


_EARLY: EmulatorServer | None = None


def start_early() -> None:
    """Start the suite's emulator now (its imports then overlap with this process's)."""
    global _EARLY
    if _EARLY is None:
        _EARLY = EmulatorServer()


def emulator_server(motors: str | None = MOTORS) -> EmulatorServer:
    """The suite's emulator on `motors` (the early one where it has that motor map; else it is closed,
    as two robots on one bus would answer each other's frames)."""
    global _EARLY
    server, _EARLY = _EARLY, None
    if server is not None and motors != MOTORS:
        server.close()
        server = None
    return server or EmulatorServer(motors)


def deploy_args(tmp: Path, policy: str, duration: float, *extra: str, motors: str | None = MOTORS) -> list[str]:
    # The policy (0.2 s steps) and the duration on the emulator's simulated clock (its joint frames,
    # one per 1/RATE_HZ s of simulated time): in the VM the simulation runs slower than real time.
    return ["--can", IFACE, "--policy", policy, "--duration", str(duration),
            "--rate", str(RATE_HZ), "--no-realtime", "--policy-clock", POLICY_CLOCK,
            *(["--sensor-rate", str(RATE_HZ)] if POLICY_CLOCK == "sensor" else []),
            "--log-bus", str(tmp / "bus.log"), "--log-csv", str(tmp / "run.csv"), "--status-every", "1",
            *(["--motors", motors] if motors else []), *extra]


def summary_of(output: str) -> dict:
    for line in reversed(output.splitlines()):
        if line.startswith("scape-deploy: summary "):
            return json.loads(line[len("scape-deploy: summary "):])
    raise AssertionError(f"no summary in the deployment output:\n{output[-3000:]}")


def deploy(tmp: Path, policy: str, duration: float, *extra: str, motors: str | None = MOTORS):
    """scape-deploy in this process (its imports are paid once for the suite)."""
    from scape.cli.deploy import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
        rc = main(deploy_args(tmp, policy, duration, *extra, motors=motors))
    out = buffer.getvalue()
    sys.stdout.write(out)  # kept in the test report
    return rc, (summary_of(out) if "scape-deploy: summary " in out else {}), out


def deploy_process(tmp: Path, policy: str, duration: float, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(_python("scape.cli.deploy", *deploy_args(tmp, policy, duration, *extra)),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for(predicate, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return False
