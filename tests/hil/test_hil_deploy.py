"""scape-deploy against scape-emulate on vcan0: the task, the safety reactions, the bus-log audit."""
from __future__ import annotations

import csv
import signal
import subprocess
import time

import pytest

from hil_support import SLOW, Emulator, deploy, deploy_args, summary_of
from scape.can.bus_log import audit_log, read_log
from scape.can.motor_config import load_motor_config

CONFIG = load_motor_config()
IDS = set(CONFIG.motor_ids)


def exits_per_motor(report) -> int:
    return report.specials.get("exit", 0)


def check_csv_stiffness(path):
    rows = list(csv.DictReader(open(path)))
    assert rows, "empty run log"
    for row in rows:
        k, k_lim = float(row["k"]), float(row["k_lim"])
        assert 0.0 <= k <= k_lim + 1e-12, row
        assert 1.0 / 25.0 - 1e-12 <= k_lim <= 1.0 + 1e-12, row
    return rows


def test_dry_run_checks_without_enabling(tmp_path):
    with Emulator() as emu:
        proc = subprocess.run(deploy_args(tmp_path, "scripted:rotate", 1.0, "--dry-run"), capture_output=True,
                              text=True, timeout=120 * SLOW)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "motors stay disabled" in proc.stdout
        status = emu.stop()
    assert "'specials': 0" in status and "'commands': 0" in status


def test_scripted_policy_runs_and_the_bus_log_passes_the_audit(tmp_path):
    with Emulator():
        rc, summary, out = deploy(tmp_path, "scripted:rotate", 6.0)
    assert rc == 0, out
    assert summary["result"] == "completed", out
    assert summary["state"] == "stopped"
    report = audit_log(tmp_path / "bus.log", CONFIG)
    assert report.ok, report.violations[:10]
    assert report.commands > 100
    assert report.specials.get("enter") == 4 and report.specials.get("exit", 0) >= 4
    rows = check_csv_stiffness(tmp_path / "run.csv")
    assert any(r["state"] == "running" for r in rows)
    # The object turned towards the goal (a full rotation needs the trained policy and 15 s).
    assert summary["phi"] * summary["goal"] >= 0.0, summary


def test_stiffness_greedy_policy_is_held_to_the_limits(tmp_path):
    with Emulator():
        rc, summary, out = deploy(tmp_path, "scripted:stiff", 3.0)
    assert rc == 0, out
    report = audit_log(tmp_path / "bus.log", CONFIG)
    assert report.ok, report.violations[:10]
    rows = check_csv_stiffness(tmp_path / "run.csv")
    assert max(float(r["k_lim"]) for r in rows) <= 1.0


@pytest.mark.parametrize("fault,expected,motor", [
    ("drop:T2_L@1.0", "reply_timeout", 1),
    ("error:T1_R=2@1.0", "motor_error", 2),
    ("corrupt:T2_R@1.0", "reply_timeout", 3),
    ("silence@1.0", None, None),
    ("sensor-silence@1.0", "sensor_timeout", -1),
])
def test_faults_are_detected_and_the_motors_switched_off(tmp_path, fault, expected, motor):
    with Emulator(fault):
        rc, summary, out = deploy(tmp_path, "scripted:rotate", 8.0)
    assert rc == 1, out
    assert summary["result"].startswith("fault"), summary
    if expected is None:
        assert summary["fault"] in ("reply_timeout", "sensor_timeout"), summary
    else:
        assert summary["fault"] == expected, summary
        assert summary["fault_motor"] == motor, summary
    if fault.startswith("corrupt"):
        assert summary["invalid_frames"] > 0
    report = audit_log(tmp_path / "bus.log", CONFIG)
    assert report.ok, report.violations[:10]
    assert report.commands_after_exit == 0
    # Every motor got exit-motor-mode, and no torque command followed.
    log = read_log(tmp_path / "bus.log")
    exited = {m.arbitration_id for m in log if bytes(m.data) == b"\xff" * 7 + b"\xfd"}
    assert exited == IDS


def test_startup_refuses_torque_when_a_motor_is_silent(tmp_path):
    with Emulator("drop:T1_L@0"):
        rc, summary, out = deploy(tmp_path, "scripted:rotate", 5.0)
    assert rc == 1, out
    assert summary["fault"] == "startup_timeout" and summary["fault_motor"] == 0, summary
    report = audit_log(tmp_path / "bus.log", CONFIG)
    for m in read_log(tmp_path / "bus.log"):
        data = bytes(m.data)
        if m.arbitration_id in IDS and data[:7] != b"\xff" * 7:
            kp_raw = ((data[3] & 0x0F) << 8) | data[4]
            assert kp_raw == 0, "a torque command before every motor had answered"
    assert report.ok


def test_sigterm_stops_in_order(tmp_path):
    with Emulator():
        proc = subprocess.Popen(deploy_args(tmp_path, "scripted:hold", 60.0), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 60 * SLOW
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "running" in line or not line:
                break
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60 * SLOW)
    summary = summary_of(out)
    assert proc.returncode == 0, out
    assert summary["result"] == "stopped by signal SIGTERM", summary
    log = read_log(tmp_path / "bus.log")
    tail = [m for m in log if m.arbitration_id in IDS][-4:]
    assert {m.arbitration_id for m in tail} == IDS
    assert all(bytes(m.data) == b"\xff" * 7 + b"\xfd" for m in tail)
