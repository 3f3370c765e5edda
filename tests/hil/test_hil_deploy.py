"""scape-deploy against scape-emulate on vcan0: the task, the safety reactions, the bus-log audit.

One emulator process serves every case (reset and faults over its stdin); the deployment runs in
this process through scape.cli.deploy.main, except the SIGTERM case, which needs a process of its
own to signal (a fork of this one, so it does not pay the imports again).
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
import os
import signal
import sys
import time

import pytest

from hil_support import IN_VM, MOTORS, RATE_HZ, SLOW, deploy, deploy_args, emulator_server, runs_here, summary_of, wait_for
from scape.can import frames
from scape.can.bus_log import audit_log, read_log
from scape.can.motor_config import load_motor_config

CONFIG = load_motor_config(MOTORS)
IDS = set(CONFIG.motor_ids)
PERIOD = 1.0 / RATE_HZ
EXIT = b"\xff" * 7 + b"\xfd"
SUCCESS_THRESHOLD = math.pi / 16  # docs/nufingers_env.md
FRAGILITY_THRESHOLD = 4.5  # N, filtered ground truth
# Exit-motor-mode must reach every motor within this many cycles of the moment the fault is
# detectable (the timeout's end, or the error reply), plus a scheduling allowance for the emulated CPU.
EXIT_WITHIN_CYCLES = 3
SCHEDULING_ALLOWANCE_S = 0.25 if IN_VM else 0.02


@pytest.fixture(scope="module")
def emulator():
    if not runs_here():  # the cases run in the VM; conftest reports their results here
        yield None
        return
    server = emulator_server()
    try:
        server.wait_ready()
        yield server
    finally:
        server.close()


def check_csv_stiffness(path):
    rows = list(csv.DictReader(open(path)))
    assert rows, "empty run log"
    for row in rows:
        k, k_lim = float(row["k"]), float(row["k_lim"])
        assert 0.0 <= k <= k_lim + 1e-12, row
        assert 1.0 / 25.0 - 1e-12 <= k_lim <= 1.0 + 1e-12, row
    return rows


def audit_clean(path):
    report = audit_log(path, CONFIG)
    assert report.ok, report.violations[:10]
    assert report.commands_after_exit == 0
    return report


def exit_frames(log):
    return [m for m in log if m.arbitration_id in IDS and bytes(m.data) == EXIT]


def check_switched_off(log, reference_time: float, timeout_cycles: int):
    """Every motor got exit-motor-mode, all in one cycle, within timeout_cycles + EXIT_WITHIN_CYCLES
    cycles of reference_time, and no torque command followed."""
    exits = exit_frames(log)
    assert {m.arbitration_id for m in exits} == IDS, "not every motor got exit-motor-mode"
    first = {i: min(m.timestamp for m in exits if m.arbitration_id == i) for i in IDS}
    spread = max(first.values()) - min(first.values())
    assert spread <= PERIOD + SCHEDULING_ALLOWANCE_S, f"exit frames spread over {spread:.3f} s"
    delay = min(first.values()) - reference_time
    limit = (timeout_cycles + EXIT_WITHIN_CYCLES) * PERIOD + SCHEDULING_ALLOWANCE_S
    assert delay <= limit, f"exit-motor-mode {delay:.3f} s after the fault became detectable (limit {limit:.3f} s)"
    t_exit = min(first.values())
    for m in log:
        if m.arbitration_id in IDS and m.timestamp > t_exit and bytes(m.data)[:7] != b"\xff" * 7:
            cmd = frames.decode_command(bytes(m.data), CONFIG.motors[m.arbitration_id - 1].model.ranges())
            assert cmd is None or cmd.kp == 0.0, f"torque command after exit: {m}"
    return delay


def last_reply_time(log, motor_index: int | None, before: float) -> float:
    """The last valid reply of a motor (None: any motor) before a time."""
    times = [m.timestamp for m in log if m.arbitration_id == CONFIG.bus.host_id and len(m.data) == 8
             and m.timestamp < before and (motor_index is None or m.data[0] == CONFIG.motors[motor_index].can_id)]
    assert times, "no reply in the log"
    return max(times)


def test_dry_run_checks_without_enabling(emulator, tmp_path):
    emulator.reset()
    rc, _, out = deploy(tmp_path, "scripted:rotate", 1.0, "--dry-run")
    assert rc == 0, out
    assert "motors stay disabled" in out
    # the emulator's sensor board was heard
    assert f"0x{CONFIG.bus.joints_id:03x}" in out, out
    status = emulator.status()
    assert status["specials"] == 0 and status["commands"] == 0, status
    assert not any(status["enabled"]), status


def test_scripted_policy_reaches_the_goal_and_the_bus_log_passes_the_audit(emulator, tmp_path):
    emulator.reset()
    rc, summary, out = deploy(tmp_path, "scripted:rotate", 15.0, "--goal", "0.6")
    status = emulator.status()
    print(f"emulator: {status}")  # its simulated clock's rate, physics lag, counters (in the report)
    assert rc == 0, out
    assert summary["result"] == "completed", out
    assert summary["state"] == "stopped"
    # The task: the object at the goal (sensor board and the emulator's true angle), and the
    # filtered ground-truth force below the fragility threshold for the whole run.
    assert abs(summary["phi"] - 0.6) < SUCCESS_THRESHOLD, summary
    assert summary["success"], summary
    # the object angle the board sent last before the motors were switched off (decoded here in
    # Python, independently of the C++ loop): after exit-motor-mode the bands turn the object back
    log = read_log(tmp_path / "bus.log")
    t_exit = min(m.timestamp for m in exit_frames(log))
    angles = [frames.decode_sensor_object(bytes(m.data)) for m in log
              if m.arbitration_id == CONFIG.bus.object_id and m.timestamp < t_exit]
    assert angles and abs(angles[-1][0] - 0.6) < SUCCESS_THRESHOLD, angles[-1:]
    assert 0.3 < status["force_peak"] < FRAGILITY_THRESHOLD, status  # it did grasp, and gently
    report = audit_clean(tmp_path / "bus.log")
    assert report.commands > 100
    assert report.specials.get("enter") == 4 and report.specials.get("exit", 0) >= 4
    rows = check_csv_stiffness(tmp_path / "run.csv")
    assert any(r["state"] == "running" for r in rows)
    # the loop counts its deadline misses; how many there are is the machine's load, measured by
    # bench/can_loop.py, not asserted here
    assert 0 <= summary["deadline_misses"] <= summary["cycles"], summary


def test_stiffness_greedy_policy_is_held_to_the_limits(emulator, tmp_path):
    emulator.reset()
    rc, summary, out = deploy(tmp_path, "scripted:stiff", 3.0)
    assert rc == 0, out
    audit_clean(tmp_path / "bus.log")
    rows = check_csv_stiffness(tmp_path / "run.csv")
    assert max(float(r["k_lim"]) for r in rows) <= 1.0
    assert max(float(r["k"]) for r in rows) > 0.9  # it did ask for (and get) the most allowed


FAULT_START = 1.0  # s after enter-motor-mode


@pytest.mark.parametrize("fault,expected,motor", [
    ("drop:T2_L", "reply_timeout", 1),
    ("error:T1_R=2", "motor_error", 2),
    ("corrupt:T2_R", "reply_timeout", 3),
    ("silence", None, None),
    ("sensor-silence", "sensor_timeout", -1),
])
def test_faults_are_detected_and_the_motors_switched_off(emulator, tmp_path, fault, expected, motor):
    emulator.reset(f"{fault}@{FAULT_START}")
    rc, summary, out = deploy(tmp_path, "scripted:rotate", 8.0)
    assert rc == 1, out
    assert summary["result"].startswith("fault"), summary
    if expected is None:  # everything silent: whichever timeout ends first
        assert summary["fault"] in ("reply_timeout", "sensor_timeout"), summary
    else:
        assert summary["fault"] == expected, summary
        assert summary["fault_motor"] == motor, summary
    if fault.startswith("corrupt"):
        assert summary["invalid_frames"] > 0
    audit_clean(tmp_path / "bus.log")
    log = read_log(tmp_path / "bus.log")
    t_exit = min(m.timestamp for m in exit_frames(log))
    if fault.startswith("error"):
        # detectable with the first reply that carries the code
        errors = [m.timestamp for m in log if m.arbitration_id == CONFIG.bus.host_id and len(m.data) == 8
                  and m.data[0] == CONFIG.motors[2].can_id and m.data[7] == 2]
        assert errors, "no reply with the error code in the log"
        check_switched_off(log, errors[0], 0)
    elif fault.startswith("sensor"):
        joints = [m.timestamp for m in log if m.arbitration_id == CONFIG.bus.joints_id and m.timestamp < t_exit]
        check_switched_off(log, max(joints), CONFIG.loop.sensor_timeout_cycles)
    else:
        timeout = CONFIG.loop.reply_timeout_cycles if motor is not None else \
            min(CONFIG.loop.reply_timeout_cycles, CONFIG.loop.sensor_timeout_cycles)
        check_switched_off(log, last_reply_time(log, motor, t_exit), timeout)
    # the emulator saw every motor leave motor mode
    assert wait_for(lambda: not any(emulator.status()["enabled"]), 5.0 * SLOW), emulator.status()


def test_startup_refuses_torque_when_a_motor_is_silent(emulator, tmp_path):
    emulator.reset("drop:T1_L@0")
    rc, summary, out = deploy(tmp_path, "scripted:rotate", 5.0)
    assert rc == 1, out
    assert summary["fault"] == "startup_timeout" and summary["fault_motor"] == 0, summary
    report = audit_log(tmp_path / "bus.log", CONFIG)
    commands = 0
    for m in read_log(tmp_path / "bus.log"):
        data = bytes(m.data)
        if m.arbitration_id in IDS and data[:7] != b"\xff" * 7:
            commands += 1
            kp_raw = ((data[3] & 0x0F) << 8) | data[4]
            kd_raw = (data[5] << 4) | (data[6] >> 4)
            assert kp_raw == 0 and kd_raw == 0, "a torque command before every motor had answered"
    assert commands > 0  # it did poll
    assert report.ok, report.violations[:10]
    assert {m.arbitration_id for m in exit_frames(read_log(tmp_path / "bus.log"))} == IDS


def test_sigterm_stops_in_order(emulator, tmp_path):
    emulator.reset()
    out_path = tmp_path / "deploy.out"
    pid = os.fork()
    if pid == 0:  # the child: scape-deploy as its own process, output to a file
        rc = 3
        try:
            fd = os.open(out_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", buffering=0), write_through=True)
            sys.stderr = sys.stdout
            from scape.cli.deploy import main

            rc = main(deploy_args(tmp_path, "scripted:hold", 60.0))
        finally:
            os._exit(rc)
    deadline = time.monotonic() + 30 * SLOW
    while time.monotonic() < deadline:
        text = out_path.read_text() if out_path.exists() else ""
        if " running " in text or "summary" in text:
            break
        time.sleep(0.05)
    time.sleep(0.5)
    os.kill(pid, signal.SIGTERM)
    t_signal = time.time()
    end = time.monotonic() + 30 * SLOW
    status = None
    while time.monotonic() < end:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    if status is None or not os.WIFEXITED(status):
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        pytest.fail("scape-deploy did not stop after SIGTERM")
    out = out_path.read_text()
    assert os.WEXITSTATUS(status) == 143, out    # 128 + SIGTERM, after the orderly stop
    summary = summary_of(out)
    assert summary["result"] == "stopped by signal SIGTERM", summary
    log = read_log(tmp_path / "bus.log")
    tail = [m for m in log if m.arbitration_id in IDS][-4:]
    assert {m.arbitration_id for m in tail} == IDS
    assert all(bytes(m.data) == EXIT for m in tail)
    exits = [m.timestamp for m in exit_frames(log)]
    assert min(exits) - t_signal < 0.2 * SLOW, "exit-motor-mode came late after the signal"
    audit_clean(tmp_path / "bus.log")
    assert wait_for(lambda: not any(emulator.status()["enabled"]), 5.0 * SLOW), emulator.status()


TRANSFER_IFACE = "vcan1"  # a bus of its own: the suite's stand-in answers every motor id on vcan0


def test_transfer_over_vcan_reaches_the_goal(tmp_path):
    """scape-transfer over SocketCAN in real time: its own stand-in (in this process) on vcan1, one
    episode with a fresh object, goal and robot dynamics, the scripted policy reaches the goal."""
    if not Path("/sys/class/net", TRANSFER_IFACE).exists():
        if IN_VM:
            pytest.fail(f"the HIL VM has no {TRANSFER_IFACE} (tests/hil/vm/init.sh creates it)")
        pytest.skip(f"no {TRANSFER_IFACE} on this kernel: ip link add dev {TRANSFER_IFACE} type vcan")
    from scape.cli.transfer import main as transfer

    out = tmp_path / "transfer.json"
    rc = transfer(["--policy", "scripted:rotate", "--bus", TRANSFER_IFACE, "--episodes", "1", "--sim-episodes", "0",
                   "--no-realtime", "--json", str(out), *(["--motors", MOTORS] if MOTORS else [])])
    assert rc == 0
    (episode,) = json.loads(out.read_text())["episodes"]
    assert episode["fault"] is None and episode["overall_success"], episode
    assert 0.3 < episode["force_peak"] < FRAGILITY_THRESHOLD, episode  # it did grasp, and gently
