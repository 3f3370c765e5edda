"""ODrive's CANSimple protocol in Python: a second implementation, independent of the C++ one
(cpp/src/can_odrive_protocol.cpp), for bus-log audits, the DBC and tests.

Layouts as ODrive publishes them (odriverobotics/ODrive docs/can-protocol.rst and
tools/odrive-cansimple.dbc): arbitration id = node_id << 5 | cmd_id, little-endian, 8-byte frames.
Values here are in the wire's units (rev, rev/s, N m).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

HEARTBEAT = 0x01
SET_AXIS_STATE = 0x07
GET_ENCODER_ESTIMATES = 0x09
SET_INPUT_POS = 0x0C
SET_POS_GAIN = 0x1A
SET_VEL_GAINS = 0x1B
AXIS_STATE_IDLE = 1
AXIS_STATE_CLOSED_LOOP_CONTROL = 8
MAX_NODE_ID = 0x3F
FEED_FORWARD_SCALE = 0.001  # Vel_FF rev/s, Torque_FF N m per count
COMMAND_NAMES = {HEARTBEAT: "Heartbeat", SET_AXIS_STATE: "Set_Axis_State",
                 GET_ENCODER_ESTIMATES: "Get_Encoder_Estimates", SET_INPUT_POS: "Set_Input_Pos",
                 SET_POS_GAIN: "Set_Pos_Gain", SET_VEL_GAINS: "Set_Vel_Gains"}
HOST_COMMANDS = (SET_AXIS_STATE, SET_INPUT_POS, SET_POS_GAIN, SET_VEL_GAINS)
AXIS_REPORTS = (HEARTBEAT, GET_ENCODER_ESTIMATES)


def frame_id(node_id: int, cmd_id: int) -> int:
    return (node_id << 5) | (cmd_id & 0x1F)


def split_id(arbitration_id: int) -> tuple[int, int]:
    """(node_id, cmd_id) of an arbitration id."""
    return (arbitration_id >> 5) & MAX_NODE_ID, arbitration_id & 0x1F


@dataclass
class InputPos:
    position: float = 0.0   # rev
    vel_ff: float = 0.0     # rev/s
    torque_ff: float = 0.0  # N m


@dataclass
class Heartbeat:
    axis_error: int = 0
    axis_state: int = 0
    motor_error: bool = False
    encoder_error: bool = False
    controller_error: bool = False
    trajectory_done: bool = False


def _i16(x: float) -> int:
    if math.isnan(x):
        return 0
    return int(min(max(round(x / FEED_FORWARD_SCALE), -32768), 32767))


def encode_input_pos(cmd: InputPos) -> bytes:
    position = 0.0 if math.isnan(cmd.position) else cmd.position
    return struct.pack("<fhh", position, _i16(cmd.vel_ff), _i16(cmd.torque_ff))


def decode_input_pos(data: bytes) -> InputPos | None:
    if len(data) != 8:
        return None
    p, v, t = struct.unpack("<fhh", data)
    return InputPos(p, v * FEED_FORWARD_SCALE, t * FEED_FORWARD_SCALE)


def encode_encoder_estimates(pos_rev: float, vel_rev_s: float) -> bytes:
    return struct.pack("<ff", pos_rev, vel_rev_s)


def decode_encoder_estimates(data: bytes) -> tuple[float, float] | None:
    return struct.unpack("<ff", data) if len(data) == 8 else None


def encode_heartbeat(h: Heartbeat) -> bytes:
    return struct.pack("<IBBBB", h.axis_error, h.axis_state, int(h.motor_error), int(h.encoder_error),
                       int(h.controller_error) | (0x80 if h.trajectory_done else 0))


def decode_heartbeat(data: bytes) -> Heartbeat | None:
    if len(data) != 8:
        return None
    err, state, motor, encoder, last = struct.unpack("<IBBBB", data)
    return Heartbeat(err, state, bool(motor & 1), bool(encoder & 1), bool(last & 1), bool(last & 0x80))


def encode_axis_state(state: int) -> bytes:
    return struct.pack("<II", state, 0)


def decode_axis_state(data: bytes) -> int | None:
    return struct.unpack("<I", data[:4])[0] if len(data) == 8 else None


def encode_gains(a: float, b: float = 0.0) -> bytes:
    """Set_Pos_Gain (pos_gain, 0) or Set_Vel_Gains (vel_gain, vel_integrator_gain)."""
    return struct.pack("<ff", a, b)


def decode_gains(data: bytes) -> tuple[float, float] | None:
    return struct.unpack("<ff", data) if len(data) == 8 else None


def gains_from_seam(kp: float, kd: float) -> tuple[float, float]:
    """(pos_gain [(rev/s)/rev], vel_gain [N m/(rev/s)]) of the seam's kp [N m/rad], kd [N m s/rad]:
    the drive's torque = vel_gain (pos_gain (p_in - p) + v_ff - v) in turns."""
    vel_gain = 2.0 * math.pi * kd
    return (kp / kd if kd > 0 else 0.0), vel_gain


def seam_from_gains(pos_gain: float, vel_gain: float) -> tuple[float, float]:
    """(kp, kd) of the drive's gains, the inverse of gains_from_seam."""
    return pos_gain * vel_gain / (2.0 * math.pi), vel_gain / (2.0 * math.pi)
