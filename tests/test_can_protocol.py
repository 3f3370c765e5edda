"""The C++ CAN codecs against cantools (an independent implementation reading our DBC) and against
the Python codecs of scape.can.frames."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scape import _core
from scape.can import frames
from scape.can.dbc import dbc_path, load_dbc, render_dbc
from scape.can.motor_config import load_motor_config

CONFIG = load_motor_config()
DB = load_dbc()
MOTOR = CONFIG.motors[0]
RANGES = MOTOR.model.ranges()
BITS = {"position": 16, "velocity": 12, "kp": 12, "kd": 12, "torque": 12}


def step(field: str) -> float:
    lo, hi = RANGES[field]
    return (hi - lo) / ((1 << BITS[field]) - 1)


def value(field):
    lo, hi = RANGES[field]
    return st.floats(lo, hi, allow_nan=False)


def test_dbc_file_is_generated_from_the_motor_map():
    assert dbc_path().read_text() == render_dbc(CONFIG), "regenerate with: python -m scape.can.dbc"


def test_dbc_messages_and_ids():
    names = {m.name: m.frame_id for m in DB.messages}
    for m in CONFIG.motors:
        assert names[f"MIT_CMD_{m.name}"] == m.can_id
    assert names["MIT_REPLY"] == CONFIG.bus.host_id
    assert names["SENSOR_JOINTS"] == CONFIG.bus.joints_id
    assert names["SENSOR_OBJECT"] == CONFIG.bus.object_id


@settings(max_examples=300, deadline=None)
@given(value("position"), value("velocity"), value("kp"), value("kd"), value("torque"),
       st.sampled_from(CONFIG.motors))
def test_command_decoded_by_cantools_equals_cpp(p, v, kp, kd, t, motor):
    data = _core.mit_encode_command(motor.can_id, p, v, kp, kd, t, RANGES)
    assert len(data) == 8
    ours = _core.mit_decode_command(data, RANGES)
    theirs = DB.decode_message(motor.can_id, data, decode_choices=False)
    for field in BITS:
        assert theirs[f"{motor.name}_cmd_{field}"] == pytest.approx(ours[field], abs=1e-9)
    sent = {"position": p, "velocity": v, "kp": kp, "kd": kd, "torque": t}
    for field in BITS:
        assert abs(ours[field] - sent[field]) <= 0.5 * step(field) + 1e-9
    # The Python codec produces the same bytes.
    assert frames.encode_command(frames.MitCommand(p, v, kp, kd, t), RANGES) == data


@settings(max_examples=200, deadline=None)
@given(value("position"), value("velocity"), value("kp"), value("kd"), value("torque"))
def test_command_encoded_by_cantools_decodes_in_cpp(p, v, kp, kd, t):
    name = MOTOR.name
    data = DB.encode_message(MOTOR.can_id, {f"{name}_cmd_position": p, f"{name}_cmd_velocity": v,
                                            f"{name}_cmd_kp": kp, f"{name}_cmd_kd": kd,
                                            f"{name}_cmd_torque": t})
    ours = _core.mit_decode_command(data, RANGES)
    if ours is None:  # all fields saturated: cantools wrote the bytes of a special frame
        return
    sent = {"position": p, "velocity": v, "kp": kp, "kd": kd, "torque": t}
    for field in BITS:
        assert abs(ours[field] - sent[field]) <= 0.5 * step(field) + 1e-9


@settings(max_examples=300, deadline=None)
@given(value("position"), value("velocity"), value("torque"), st.integers(-40, 215), st.integers(0, 6),
       st.sampled_from(CONFIG.motors))
def test_reply_decoded_by_cantools_equals_cpp(p, v, t, temperature, error, motor):
    data = _core.mit_encode_reply(motor.can_id, p, v, t, temperature, error, RANGES, True)
    assert len(data) == 8 and data[0] == motor.can_id
    ours = _core.mit_decode_reply(data, RANGES)
    theirs = DB.decode_message(CONFIG.bus.host_id, data, decode_choices=False)
    assert theirs["motor_id"] == motor.can_id
    for field in ("position", "velocity", "torque"):
        assert theirs[f"{motor.name}_{field}"] == pytest.approx(ours[field], abs=1e-9)
    assert theirs[f"{motor.name}_temperature"] == ours["temperature"] == temperature
    assert theirs[f"{motor.name}_error"] == ours["error"] == error
    assert frames.encode_reply(frames.MitReply(motor.can_id, p, v, t, temperature, error), RANGES) == data


def test_reply_error_codes_have_names():
    data = _core.mit_encode_reply(1, 0.0, 0.0, 0.0, 25.0, 2, RANGES, True)
    assert DB.decode_message(CONFIG.bus.host_id, data)["T1_L_error"] == "over_current"


def test_basic_reply_is_six_bytes():
    data = _core.mit_encode_reply(3, 1.0, 2.0, 3.0, 0.0, 0, RANGES, False)
    assert len(data) == 6
    ours = _core.mit_decode_reply(data, RANGES)
    assert ours["error"] == 0 and ours["position"] == pytest.approx(1.0, abs=step("position"))
    assert frames.decode_reply(data, RANGES).position == pytest.approx(ours["position"], abs=1e-12)


@pytest.mark.parametrize("which,last", [("enter", 0xFC), ("exit", 0xFD), ("zero", 0xFE)])
def test_special_frames(which, last):
    data = _core.mit_special_frame(which)
    assert data == b"\xff" * 7 + bytes([last]) == frames.special_frame(last)
    assert _core.mit_decode_command(data, RANGES) is None
    assert frames.special_kind(data) == last


def test_saturated_command_is_never_a_special_frame():
    data = _core.mit_encode_command(1, 1e3, 1e3, 1e6, 1e6, 1e3, RANGES)
    assert frames.special_kind(data) is None
    assert _core.mit_decode_command(data, RANGES) is not None


def test_nan_command_is_zero_gain():
    data = _core.mit_encode_command(1, math.nan, math.nan, math.nan, math.nan, math.nan, RANGES)
    theirs = DB.decode_message(1, data)
    assert theirs["T1_L_cmd_kp"] == 0 and theirs["T1_L_cmd_kd"] == 0
    assert abs(theirs["T1_L_cmd_position"]) <= step("position")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4), st.integers(0, 15), st.integers(0, 15))
def test_sensor_joints_decoded_by_cantools_equals_cpp(q, counter, status):
    data = _core.encode_sensor_joints(q, counter, status)
    ours = _core.decode_sensor_joints(data)
    theirs = DB.decode_message(CONFIG.bus.joints_id, data)
    for i, name in enumerate(("q_L1", "q_L2", "q_R1", "q_R2")):
        assert theirs[name] == pytest.approx(ours["q"][i], abs=1e-9)
        assert abs(ours["q"][i] - q[i]) <= math.pi / ((1 << 14) - 1) + 1e-9
    assert theirs["joints_counter"] == ours["counter"] == counter
    assert theirs["joints_status"] == ours["status"] == status
    assert frames.encode_sensor_joints(q, counter, status) == data


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-100, 100), st.integers(0, 255), st.integers(0, 7))
def test_sensor_object_decoded_by_cantools_equals_cpp(angle, force, counter, status):
    data = _core.encode_sensor_object(angle, force, counter, status)
    assert len(data) == 6
    ours = _core.decode_sensor_object(data)
    theirs = DB.decode_message(CONFIG.bus.object_id, data)
    assert theirs["object_angle"] == pytest.approx(ours["angle"], abs=1e-9)
    assert theirs["object_force"] == pytest.approx(ours["force"], abs=1e-9)
    assert theirs["object_counter"] == ours["counter"] == counter
    assert theirs["object_status"] == ours["status"] == status
    assert frames.encode_sensor_object(angle, force, counter, status) == data
