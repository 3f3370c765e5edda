"""Frame codecs in Python for the MIT motor protocol and the NuFingers sensor board.

A second implementation, independent of the C++ one (cpp/src/can_*_protocol.cpp), used by the
emulator and by bus-log audits; the layouts are documented in docs/can_protocol.md and in
hardware/nufingers/nufingers.dbc. Values are clamped into their ranges and rounded to nearest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

ENTER_MOTOR_MODE = 0xFC
EXIT_MOTOR_MODE = 0xFD
SET_ZERO = 0xFE
SPECIAL_NAMES = {ENTER_MOTOR_MODE: "enter", EXIT_MOTOR_MODE: "exit", SET_ZERO: "zero"}

JOINT_BITS = 14
JOINT_RANGE = (-math.pi, math.pi)
OBJECT_ANGLE_RANGE = (-math.pi, math.pi)
OBJECT_FORCE_RANGE = (-100.0, 100.0)
TEMPERATURE_OFFSET = 40


def to_uint(x: float, lo: float, hi: float, bits: int) -> int:
    full = (1 << bits) - 1
    if not hi > lo:
        return 0
    if math.isnan(x):
        x = 0.0
    x = min(max(x, lo), hi)
    # C's nearbyint rounds half to even, as Python's round does.
    return min(max(round((x - lo) * full / (hi - lo)), 0), full)


def from_uint(raw: int, lo: float, hi: float, bits: int) -> float:
    return lo + raw * (hi - lo) / ((1 << bits) - 1)


@dataclass
class MitCommand:
    position: float = 0.0
    velocity: float = 0.0
    kp: float = 0.0
    kd: float = 0.0
    torque: float = 0.0


@dataclass
class MitReply:
    motor_id: int
    position: float
    velocity: float
    torque: float
    temperature: float = 0.0
    error: int = 0


def special_frame(which: int) -> bytes:
    return b"\xff" * 7 + bytes([which])


def special_kind(data: bytes) -> int | None:
    """The special-frame code (0xFC/0xFD/0xFE) of a frame, or None for any other frame."""
    if len(data) == 8 and data[:7] == b"\xff" * 7 and data[7] in SPECIAL_NAMES:
        return data[7]
    return None


def encode_command(cmd: MitCommand, ranges: dict) -> bytes:
    p = to_uint(cmd.position, *ranges["position"], 16)
    v = to_uint(cmd.velocity, *ranges["velocity"], 12)
    kp = to_uint(cmd.kp, *ranges["kp"], 12)
    kd = to_uint(cmd.kd, *ranges["kd"], 12)
    t = to_uint(cmd.torque, *ranges["torque"], 12)
    if p == 0xFFFF and v == 0xFFF and kp == 0xFFF and kd == 0xFFF and t >= 0xFF0:
        kd = 0xFFE
    word = (p << 48) | (v << 36) | (kp << 24) | (kd << 12) | t
    return word.to_bytes(8, "big")


def decode_command(data: bytes, ranges: dict) -> MitCommand | None:
    if len(data) != 8 or special_kind(data) is not None:
        return None
    w = int.from_bytes(data, "big")
    return MitCommand(
        position=from_uint(w >> 48, *ranges["position"], 16),
        velocity=from_uint((w >> 36) & 0xFFF, *ranges["velocity"], 12),
        kp=from_uint((w >> 24) & 0xFFF, *ranges["kp"], 12),
        kd=from_uint((w >> 12) & 0xFFF, *ranges["kd"], 12),
        torque=from_uint(w & 0xFFF, *ranges["torque"], 12),
    )


def encode_reply(reply: MitReply, ranges: dict, extended: bool = True) -> bytes:
    p = to_uint(reply.position, *ranges["position"], 16)
    v = to_uint(reply.velocity, *ranges["velocity"], 12)
    t = to_uint(reply.torque, *ranges["torque"], 12)
    head = bytes([reply.motor_id & 0xFF]) + ((p << 24) | (v << 12) | t).to_bytes(5, "big")
    if not extended:
        return head
    temp = 0.0 if math.isnan(reply.temperature) else reply.temperature
    return head + bytes([min(max(round(temp + TEMPERATURE_OFFSET), 0), 255), reply.error & 0xFF])


def decode_reply(data: bytes, ranges: dict) -> MitReply | None:
    if len(data) not in (6, 8):
        return None
    w = int.from_bytes(data[1:6], "big")
    extended = len(data) == 8
    return MitReply(
        motor_id=data[0],
        position=from_uint(w >> 24, *ranges["position"], 16),
        velocity=from_uint((w >> 12) & 0xFFF, *ranges["velocity"], 12),
        torque=from_uint(w & 0xFFF, *ranges["torque"], 12),
        temperature=float(data[6] - TEMPERATURE_OFFSET) if extended else 0.0,
        error=data[7] if extended else 0,
    )


def encode_sensor_joints(q, counter: int, status: int = 0) -> bytes:
    word = 0
    for i, angle in enumerate(q):
        word |= to_uint(float(angle), *JOINT_RANGE, JOINT_BITS) << (50 - 14 * i)
    word |= (counter & 0xF) << 4 | (status & 0xF)
    return word.to_bytes(8, "big")


def decode_sensor_joints(data: bytes):
    """(q [L1, L2, R1, R2], counter, status) or None."""
    if len(data) != 8:
        return None
    w = int.from_bytes(data, "big")
    q = [from_uint((w >> (50 - 14 * i)) & 0x3FFF, *JOINT_RANGE, JOINT_BITS) for i in range(4)]
    return q, (w >> 4) & 0xF, w & 0xF


def encode_sensor_object(angle: float, force: float, counter: int, status: int = 0) -> bytes:
    a = to_uint(angle, *OBJECT_ANGLE_RANGE, 16)
    f = to_uint(force, *OBJECT_FORCE_RANGE, 16)
    return a.to_bytes(2, "big") + f.to_bytes(2, "big") + bytes([counter & 0xFF, status & 0xFF])


def decode_sensor_object(data: bytes):
    """(angle, force, counter, status) or None."""
    if len(data) != 6:
        return None
    return (from_uint(int.from_bytes(data[0:2], "big"), *OBJECT_ANGLE_RANGE, 16),
            from_uint(int.from_bytes(data[2:4], "big"), *OBJECT_FORCE_RANGE, 16), data[4], data[5])
