"""motors.yaml: the shipped map loads, agrees with the robot description, and every mistake is
reported as one line that names the field."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from scape.can.motor_config import (ACTUATOR_NAMES, MotorConfigError, backend_config, default_motor_config_path,
                                    load_motor_config, parse_motor_config)

RAW = yaml.safe_load(default_motor_config_path().read_text())


def test_shipped_map_loads():
    cfg = load_motor_config()
    assert [m.name for m in cfg.motors] == list(ACTUATOR_NAMES)
    assert cfg.motor_ids == (1, 2, 3, 4)
    assert cfg.loop.rate_hz == 500 and cfg.bus.sensor_rate_hz == 500
    m = cfg.motors[0]
    assert m.model.position == (-12.5, 12.5) and m.model.torque == (-18.0, 18.0)
    assert m.model.kp == (0.0, 500.0) and m.model.kd == (0.0, 5.0)


def test_agrees_with_the_robot_description():
    robot = yaml.safe_load((default_motor_config_path().parent / "nufingers.yaml").read_text())
    cfg = load_motor_config()
    for i, m in enumerate(cfg.motors):
        assert m.tendon_per_motor_rad == pytest.approx(robot["motor_pulley_radius"])
        assert list(m.motor_limits) == pytest.approx(robot["motor_limits"])
        assert m.joint_limits == (robot["joint_limits"]["lower"][i], robot["joint_limits"]["upper"][i])


def test_unit_conversion_round_trip():
    m = load_motor_config().motors[1]
    assert m.motor_from_tendon(0.0285) == pytest.approx(1.0)
    assert m.tendon_from_motor(m.motor_from_tendon(-0.02)) == pytest.approx(-0.02)


def test_backend_config_dict():
    d = backend_config(load_motor_config(), rate_hz=200)
    assert d["startup_timeout_cycles"] == 200
    assert [m["can_id"] for m in d["motors"]] == [1, 2, 3, 4]
    assert d["motors"][0]["ranges"]["kp"] == (0.0, 500.0)


def broken(edit):
    data = copy.deepcopy(RAW)
    edit(data)
    with pytest.raises(MotorConfigError) as info:
        parse_motor_config(data, Path("motors.yaml"))
    message = str(info.value)
    assert "\n" not in message and message.startswith("motors.yaml: ")
    return message


@pytest.mark.parametrize("edit,expected", [
    (lambda d: d["motors"][2].__setitem__("kp", 600.0), "motors[2].kp = 600.0 is outside the model's kp range"),
    (lambda d: d["motors"][0].__setitem__("kd", -1.0), "motors[0].kd = -1.0 must be >= 0"),
    (lambda d: d["motors"][1].__setitem__("can_id", 1), "motors[1].can_id = 0x001 is used twice"),
    (lambda d: d["motors"][1].__setitem__("can_id", 0x010), "collides with bus.sensor_board.joints_id"),
    (lambda d: d["motors"][1].__setitem__("can_id", 0x800), "motors[1].can_id = 2048 must be in [1, 2047]"),
    (lambda d: d["motors"][3].__setitem__("direction", 2), "motors[3].direction = 2 must be 1 or -1"),
    (lambda d: d["motors"][3].__setitem__("model", "AK10-9"), "motors[3].model = 'AK10-9' is not one of"),
    (lambda d: d["motors"][0].__setitem__("name", "T2_L"), "motors[0].name = 'T2_L' must be 'T1_L'"),
    (lambda d: d["motors"][0].__setitem__("motor_limits", [-20, 3]), "exceed the model's position range"),
    (lambda d: d["motors"][0].__setitem__("motor_limits", [3, -3]), "needs min < max"),
    (lambda d: d["motors"][0].__setitem__("joint_limits", [0]), "must be a list [min, max]"),
    (lambda d: d["motors"][0].__setitem__("tendon_per_motor_rad", 0), "tendon_per_motor_rad = 0 must be > 0"),
    (lambda d: d["motors"][0].pop("zero_offset"), "motors[0].zero_offset is missing"),
    (lambda d: d["motors"][0].__setitem__("kp", "stiff"), "motors[0].kp = 'stiff' must be a finite number"),
    (lambda d: d["motors"][0].__setitem__("kp", 0.0), "gives no position loop"),
    (lambda d: d["motors"].pop(), "must list 4 motors"),
    (lambda d: d["models"]["AK80-9"].__setitem__("reply", "long"), "must be 'extended' or 'basic'"),
    (lambda d: d["models"]["AK80-9"].__setitem__("kp", [-1, 500]), "must not go below 0"),
    (lambda d: d["loop"].__setitem__("rate_hz", 5000), "above 2000 Hz"),
    (lambda d: d["loop"].__setitem__("safe_k", 2.0), "must be <= k_max"),
    (lambda d: d["bus"].__setitem__("host_id", 0x011), "three different CAN ids"),
    (lambda d: d.pop("bus"), "bus is missing"),
    (lambda d: d["bus"]["sensor_board"].pop("rate_hz"), "bus.sensor_board.rate_hz is missing"),
    (lambda d: d["bus"]["sensor_board"].__setitem__("rate_hz", 0), "bus.sensor_board.rate_hz = 0 must be > 0"),
    (lambda d: d["bus"]["sensor_board"].__setitem__("rate_hz", "fast"), "rate_hz = 'fast' must be a finite number"),
    (lambda d: d["bus"]["sensor_board"].__setitem__("rate_hz", 4000), "rate_hz = 4000.0 is above 2000 Hz"),
    (lambda d: d["bus"]["sensor_board"].__setitem__("rate_hz", 100),
     "loop.rate_hz = 500: a loop at 500 Hz is faster than the sensor board sends joint frames (100 Hz"),
])
def test_errors_name_the_field(edit, expected):
    assert expected in broken(edit)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(MotorConfigError, match="cannot be read"):
        load_motor_config(tmp_path / "nope.yaml")
    bad = tmp_path / "motors.yaml"
    bad.write_text("motors: [\n")
    with pytest.raises(MotorConfigError, match="not valid YAML"):
        load_motor_config(bad)


def test_the_hil_vm_map_runs_loop_and_board_at_50_hz():
    cfg = load_motor_config(Path(__file__).parent / "hil" / "motors_vm.yaml")
    assert cfg.loop.rate_hz == 50 and cfg.bus.sensor_rate_hz == 50
