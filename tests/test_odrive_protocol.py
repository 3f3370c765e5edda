"""ODrive CANSimple, the second motor protocol behind the seam: the C++ codec against the frame
layouts ODrive publishes (odriverobotics/ODrive docs/can-protocol.rst and tools/odrive-cansimple.dbc,
written out below), against the independent Python codec (scape.can.odrive) and against cantools
reading our generated DBC; the ODrive motor map; the bus-log audit; NuFingers in lock-step on
ODrive axes through the Python bindings."""
from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scape import _core
from scape.can import odrive
from scape.can.bus_log import audit_log
from scape.can.dbc import dbc_path, load_dbc, render_dbc
from scape.can.motor_config import MotorConfigError, backend_config, load_motor_config, parse_motor_config
from scape.can.motor_protocols import PROTOCOLS
from scape.paths import hardware_dir

MAP = hardware_dir("nufingers") / "motors_odrive.yaml"
CONFIG = load_motor_config(MAP)
MOTOR = CONFIG.motors[0]
RANGES = MOTOR.model.ranges()
PROTOCOL = "odrive_cansimple"
TWO_PI = 2.0 * math.pi

# The vendor's layouts, written from ODrive's documentation: (cmd_id, struct format, fields).
VENDOR = {
    "Heartbeat": (0x01, "<IBBBB"),               # Axis_Error u32, Axis_State u8, 3 flag bytes
    "Set_Axis_State": (0x07, "<I4x"),            # Axis_Requested_State u32
    "Get_Encoder_Estimates": (0x09, "<ff"),      # Pos_Estimate rev, Vel_Estimate rev/s
    "Set_Input_Pos": (0x0C, "<fhh"),             # Input_Pos rev, Vel_FF 0.001 rev/s, Torque_FF 0.001 N m
    "Set_Pos_Gain": (0x1A, "<f4x"),              # Pos_Gain (rev/s)/rev
    "Set_Vel_Gains": (0x1B, "<ff"),              # Vel_Gain N m/(rev/s), Vel_Integrator_Gain
}


def vendor_id(node: int, name: str) -> int:
    return node << 5 | VENDOR[name][0]


def test_the_cpp_and_python_sides_know_the_same_protocols():
    assert sorted(_core.motor_protocol_names()) == sorted(PROTOCOLS)


def test_command_frame_has_the_vendors_layout():
    fid, data = _core.motor_command_frame(PROTOCOL, 3, TWO_PI * 0.5, TWO_PI * 1.25, 100.0, 1.0, -0.5, RANGES)
    assert fid == vendor_id(3, "Set_Input_Pos") == 0x06C
    pos, vel, tau = struct.unpack(VENDOR["Set_Input_Pos"][1], data)
    assert (pos, vel, tau) == (0.5, 1250, -500)
    assert data == bytes.fromhex("0000003f" "e204" "0cfe")  # 0.5 = 0x3F000000; 1250 = 0x04E2; -500 = 0xFE0C


@settings(max_examples=200, deadline=None)
@given(st.floats(-12.5, 12.5), st.floats(-20.0, 20.0), st.floats(-18.0, 18.0), st.integers(1, 63))
def test_command_frames_equal_the_python_codec_and_cantools(position, velocity, torque, node):
    fid, data = _core.motor_command_frame(PROTOCOL, node, position, velocity, 100.0, 1.0, torque, RANGES)
    assert fid == odrive.frame_id(node, odrive.SET_INPUT_POS)
    ours = odrive.encode_input_pos(odrive.InputPos(position / TWO_PI, velocity / TWO_PI, torque))
    assert data == ours
    decoded = odrive.decode_input_pos(data)
    assert decoded.position * TWO_PI == pytest.approx(position, abs=1e-5)
    assert decoded.vel_ff * TWO_PI == pytest.approx(velocity, abs=TWO_PI * 0.0005 + 1e-9)
    assert decoded.torque_ff == pytest.approx(torque, abs=0.0005 + 1e-9)


def test_generated_dbc_decodes_our_frames_with_cantools():
    db = load_dbc(dbc_path("nufingers_odrive.dbc"))
    for m in CONFIG.motors:
        fid, data = _core.motor_command_frame(PROTOCOL, m.can_id, 1.0, 0.0, m.kp, m.kd, 0.25, RANGES)
        sig = db.decode_message(fid, data)
        assert sig[f"{m.name}_Input_Pos"] == pytest.approx(1.0 / TWO_PI, rel=1e-6)
        assert sig[f"{m.name}_Vel_FF"] == 0 and sig[f"{m.name}_Torque_FF"] == pytest.approx(0.25)
        frames = _core.motor_report_frames(PROTOCOL, 0, m.can_id, -2.0, 3.0, error=0x20, enabled=True,
                                           status=True, ranges=RANGES)
        (eid, edata), (hid, hdata) = frames
        est = db.decode_message(eid, edata)
        assert est[f"{m.name}_Pos_Estimate"] == pytest.approx(-2.0 / TWO_PI, rel=1e-6)
        assert est[f"{m.name}_Vel_Estimate"] == pytest.approx(3.0 / TWO_PI, rel=1e-6)
        hb = db.decode_message(hid, hdata)
        assert hb[f"{m.name}_Axis_Error"] == 0x20 and hb[f"{m.name}_Axis_State"] == 8


def test_dbc_file_is_generated_from_the_odrive_map():
    assert dbc_path("nufingers_odrive.dbc").read_text() == render_dbc(CONFIG)


def test_engage_and_disable_frames_have_the_vendors_layout():
    frames = _core.motor_engage_frames(PROTOCOL, 2, 0.3, 100.0, 1.0, RANGES)
    assert [f for f, _ in frames] == [vendor_id(2, "Set_Vel_Gains"), vendor_id(2, "Set_Pos_Gain"),
                                      vendor_id(2, "Set_Input_Pos"), vendor_id(2, "Set_Axis_State")]
    vel_gain, integrator = struct.unpack(VENDOR["Set_Vel_Gains"][1], frames[0][1])
    (pos_gain,) = struct.unpack(VENDOR["Set_Pos_Gain"][1], frames[1][1])
    assert vel_gain == pytest.approx(TWO_PI * 1.0, rel=1e-6) and integrator == 0.0
    assert pos_gain == pytest.approx(100.0, rel=1e-6)
    assert odrive.seam_from_gains(pos_gain, vel_gain) == pytest.approx((100.0, 1.0), rel=1e-6)
    assert struct.unpack(VENDOR["Set_Axis_State"][1], frames[3][1]) == (8,)  # CLOSED_LOOP_CONTROL
    ((fid, data),) = _core.motor_disable_frames(PROTOCOL, 2, RANGES)
    assert fid == 0x047 and struct.unpack(VENDOR["Set_Axis_State"][1], data) == (1,)  # IDLE
    drive = _core.motor_handle_frame(PROTOCOL, 2, frames, RANGES)
    assert drive["enabled"] and drive["command"][2:4] == pytest.approx((100.0, 1.0), rel=1e-5)


def test_reports_decode_at_the_host_and_a_heartbeat_carries_the_axis_error():
    hb = struct.pack(VENDOR["Heartbeat"][1], 0x80000001, 8, 0, 1, 0x80)  # ODrive's own example frame
    r = _core.motor_decode_reply(PROTOCOL, vendor_id(1, "Heartbeat"), hb, RANGES)
    assert r["motor_id"] == 1 and not r["state"] and r["status"] and r["error"] == 0x80000001 and r["enabled"]
    est = struct.pack(VENDOR["Get_Encoder_Estimates"][1], -2.5, 0.25)
    r = _core.motor_decode_reply(PROTOCOL, vendor_id(4, "Get_Encoder_Estimates"), est, RANGES)
    assert r["motor_id"] == 4 and r["state"] and not r["status"]
    assert r["position"] == pytest.approx(-2.5 * TWO_PI) and r["velocity"] == pytest.approx(0.25 * TWO_PI)
    assert odrive.decode_heartbeat(hb) == odrive.Heartbeat(0x80000001, 8, False, True, False, True)
    assert _core.motor_decode_reply(PROTOCOL, vendor_id(4, "Set_Input_Pos"), est, RANGES) is None


def test_the_odrive_map_loads_and_names_its_protocol():
    assert [m.model.protocol for m in CONFIG.motors] == [PROTOCOL] * 4
    assert [m["protocol"] for m in backend_config(CONFIG)["motors"]] == [PROTOCOL] * 4
    assert all(not m.model.extended_reply for m in CONFIG.motors)


def _edited(edit):
    import yaml

    data = yaml.safe_load(MAP.read_text())
    edit(data)
    return data


@pytest.mark.parametrize("edit, expected", [
    (lambda d: d["models"]["odrive-d5065"].__setitem__("protocol", "canopen"), "is not one of"),
    (lambda d: d["motors"][0].__setitem__("can_id", 0x040), "at most 0x3F"),
    (lambda d: d["motors"][2].__setitem__("kd", 0.0), "needs kd > 0"),
    (lambda d: d["motors"][1].__setitem__("can_id", 0x001), "is used twice"),
])
def test_odrive_map_errors_name_the_field(edit, expected):
    with pytest.raises(MotorConfigError, match=expected):
        parse_motor_config(_edited(edit), MAP)


def test_node_zero_collides_with_the_sensor_board():
    data = _edited(lambda d: d["motors"][0].__setitem__("can_id", 0))
    with pytest.raises(MotorConfigError):  # node 0's ids include 0x010 / 0x011 (or can_id 0 is refused)
        parse_motor_config(data, MAP)


def _log(path, frames):
    lines = [f"({1000.0 + 0.002 * i:.6f}) vcan0 {fid:03X}#{data.hex().upper()}" for i, (fid, data) in enumerate(frames)]
    path.write_text("\n".join(lines) + "\n")


def test_the_audit_passes_a_clean_odrive_run_and_catches_violations(tmp_path):
    m = CONFIG.motors[1]
    engage = _core.motor_engage_frames(PROTOCOL, m.can_id, 0.2, m.kp, m.kd, RANGES)
    command = _core.motor_command_frame(PROTOCOL, m.can_id, 0.4, 0.0, m.kp, m.kd, 0.0, RANGES)
    report = _core.motor_report_frames(PROTOCOL, 0, m.can_id, 0.2, 0.0, ranges=RANGES)
    idle = _core.motor_disable_frames(PROTOCOL, m.can_id, RANGES)
    _log(tmp_path / "clean.log", report + engage + [command] + report + idle)
    clean = audit_log(tmp_path / "clean.log", CONFIG)
    assert clean.ok, clean.violations
    assert clean.commands == 2 and clean.replies == 4 and clean.specials == {"enter": 1, "exit": 1}

    far = _core.motor_command_frame(PROTOCOL, m.can_id, 3.5, 0.0, m.kp, m.kd, 0.0, RANGES)  # limits [-3, 3]
    stiff = _core.motor_engage_frames(PROTOCOL, m.can_id, 0.2, 2 * m.kp, m.kd, RANGES)
    _log(tmp_path / "bad.log", engage + [far] + stiff[:2] + idle + [command])
    bad = audit_log(tmp_path / "bad.log", CONFIG)
    text = " | ".join(bad.violations)
    assert "position 3.5000 outside" in text and "kp 200.000 above 100.0" in text
    assert bad.commands_after_exit == 1 and "after the axis was idled" in text


def test_nufingers_on_odrive_axes_in_lock_step_through_the_bindings():
    from scape.can.emulator import EmulatedNuFingers
    from scape.tasks.nufingers.robot import nufingers_controller_config

    rate = 500.0
    bus = _core.LoopbackBus()
    robot = EmulatedNuFingers(CONFIG, bus=bus, sensor_rate_hz=rate)
    loop = _core.HardwareLoop.loopback(bus, backend_config(CONFIG, rate_hz=rate), nufingers_controller_config(1 / rate),
                                       rate_hz=rate, realtime=False)
    assert _core.step_lockstep(loop, robot.robot, 10) == 10
    t0 = loop.telemetry()
    assert t0["state"] == "running", t0["fault"]
    target = list(t0["x"])
    target[0] += 0.01
    for _ in range(40):
        loop.set_setpoint(target, 1.0, 1.0)
        _core.step_lockstep(loop, robot.robot, 10)
    t = loop.telemetry()
    assert t["state"] == "running", t["fault"]
    assert t["x"][0] == pytest.approx(t0["x"][0] + 0.01, abs=0.002)
    assert len(t["q"]) == 4 and t["invalid_frames"] == 0
    with pytest.raises(ValueError, match="4 entries"):
        loop.set_setpoint([0.0, 0.0], 1.0, 1.0)
    loop.finish_steps()
    _core.step_lockstep(loop, robot.robot, 1)
    assert not any(robot.status()["enabled"])


def test_a_map_of_another_robot_may_have_another_motor_count():
    def two_motors(d):
        d["robot"] = "two_link_arm"
        d["motors"] = d["motors"][:2]
        d["motors"][0]["name"], d["motors"][1]["name"] = "shoulder", "elbow"

    config = parse_motor_config(_edited(two_motors), MAP)
    assert [m.name for m in config.motors] == ["shoulder", "elbow"]
    assert len(backend_config(config)["motors"]) == 2
    with pytest.raises(MotorConfigError, match="must list 1..4 motors"):
        parse_motor_config(_edited(lambda d: (two_motors(d), d.__setitem__("motors", []))), MAP)
    with pytest.raises(MotorConfigError, match="must list 4 motors"):  # NuFingers keeps its order
        parse_motor_config(_edited(lambda d: d["motors"].pop()), MAP)
