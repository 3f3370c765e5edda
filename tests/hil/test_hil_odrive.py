"""NuFingers on ODrive axes (CANSimple) over vcan0: scape-emulate speaking ODrive's protocol, scape-deploy
with the ODrive motor map, the task reached, and the bus log's independent audit clean. The same
robot, controller and policy as test_hil_deploy.py; only the motor protocol differs."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from hil_support import IN_VM, deploy, emulator_server, runs_here
from scape.can import odrive
from scape.can.bus_log import audit_log, read_log
from scape.can.motor_config import load_motor_config
from scape.paths import hardware_dir

# In the VM the VM's timing (tests/hil/motors_vm_odrive.yaml); on a kernel with vcan the robot's own map.
MOTORS = str(Path(__file__).with_name("motors_vm_odrive.yaml") if IN_VM else hardware_dir("nufingers") / "motors_odrive.yaml")
CONFIG = load_motor_config(MOTORS)
SUCCESS_THRESHOLD = math.pi / 16  # docs/nufingers_env.md
FRAGILITY_THRESHOLD = 4.5  # N, filtered ground truth


@pytest.fixture(scope="module")
def emulator():
    if not runs_here():  # the cases run in the VM; conftest reports their results here
        yield None
        return
    server = emulator_server(MOTORS)
    try:
        server.wait_ready()
        yield server
    finally:
        server.close()


def test_scripted_policy_on_odrive_axes_reaches_the_goal_and_the_bus_log_passes_the_audit(emulator, tmp_path):
    emulator.reset()
    rc, summary, out = deploy(tmp_path, "scripted:rotate", 15.0, "--goal", "0.6", motors=MOTORS)
    status = emulator.status()
    print(f"emulator: {status}")
    assert rc == 0, out
    assert summary["result"] == "completed", out
    assert summary["state"] == "stopped"
    assert abs(summary["phi"] - 0.6) < SUCCESS_THRESHOLD, summary
    assert summary["success"], summary
    assert 0.3 < status["force_peak"] < FRAGILITY_THRESHOLD, status
    report = audit_log(tmp_path / "bus.log", CONFIG)
    assert report.ok, report.violations[:10]
    assert report.commands_after_exit == 0
    assert report.commands > 100
    assert report.specials.get("enter") == 4 and report.specials.get("exit", 0) >= 4
    # Only CANSimple frames and the sensor board's on the bus: no MIT frame, no unknown id.
    log = read_log(tmp_path / "bus.log")
    nodes = {m.can_id for m in CONFIG.motors}
    sensor = {CONFIG.bus.joints_id, CONFIG.bus.object_id}
    others = [m for m in log if m.arbitration_id not in sensor and odrive.split_id(m.arbitration_id)[0] not in nodes]
    assert not others, others[:5]
    assert not any(bytes(m.data) == b"\xff" * 7 + b"\xfd" for m in log)
    assert not any(status["enabled"]), status
