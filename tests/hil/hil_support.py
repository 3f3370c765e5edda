"""Start the emulator and the deployment as the user would (their CLIs, separate processes) on vcan0."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

IN_VM = os.environ.get("SCAPE_HIL_IN_VM") == "1"
# The VM emulates its CPU: a lower loop rate and looser timing there.
RATE_HZ = 100 if IN_VM else 500
SLOW = 4.0 if IN_VM else 1.0
IFACE = "vcan0"
MOTORS = str(Path(__file__).with_name("motors_vm.yaml")) if IN_VM else None


def _python(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


class Emulator:
    def __init__(self, *faults: str, extra: tuple[str, ...] = ()):
        args = ["--can", IFACE, "--sensor-rate", str(RATE_HZ)]
        if IN_VM:
            args += ["--motors", MOTORS, "--physics-dt", "0.005"]
        for f in faults:
            args += ["--fault", f]
        self.proc = subprocess.Popen(_python("scape.cli.emulate", *args, *extra), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        line = self.proc.stdout.readline()  # printed once the emulator is on the bus
        if "NuFingers on" not in line:
            self.proc.kill()
            raise RuntimeError(f"emulator did not start: {line}{self.proc.stdout.read()}")

    def stop(self) -> str:
        self.proc.terminate()
        try:
            out, _ = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def deploy_args(tmp: Path, policy: str, duration: float, *extra: str) -> list[str]:
    return _python("scape.cli.deploy", "--can", IFACE, "--policy", policy, "--duration", str(duration),
                   "--rate", str(RATE_HZ), "--no-realtime", "--log-bus", str(tmp / "bus.log"),
                   "--log-csv", str(tmp / "run.csv"), "--status-every", "1",
                   *(["--motors", MOTORS] if MOTORS else []), *extra)


def summary_of(output: str) -> dict:
    for line in reversed(output.splitlines()):
        if line.startswith("scape-deploy: summary "):
            return json.loads(line[len("scape-deploy: summary "):])
    raise AssertionError(f"no summary in the deployment output:\n{output[-3000:]}")


def deploy(tmp: Path, policy: str, duration: float, *extra: str, timeout: float = 120.0):
    proc = subprocess.run(deploy_args(tmp, policy, duration, *extra), capture_output=True, text=True,
                          timeout=timeout * SLOW)
    out = proc.stdout + proc.stderr
    return proc.returncode, summary_of(out), out


def wait_for(predicate, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return False
