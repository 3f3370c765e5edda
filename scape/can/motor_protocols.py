"""The motor protocols a motor map can name (``models.<model>.protocol``), on the Python side: the ids
each uses, its checks of the motor map, its DBC messages and its bus-log audit. The C++ side of the
same names is cpp/include/scape/can/motor_protocol.hpp (``scape._core.motor_protocol_names()``).

A protocol is one class here plus its codec module (``frames`` for MIT, ``odrive`` for CANSimple);
docs/hardware.md lists the files a new one touches.
"""
from __future__ import annotations

import math

from scape.can import frames, odrive

MIT_ERROR_CODES = {0: "none", 1: "over_temperature", 2: "over_current", 3: "over_voltage",
                   4: "under_voltage", 5: "encoder_fault", 6: "phase_current_unbalance"}


def _num(x: float) -> str:
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _signal(name: str, start: int, bits: int, lo: float, hi: float, unit: str, receiver: str,
            mux: str = "", signed: bool = False) -> str:
    """A big-endian (Motorola) signal scaled linearly over [lo, hi]."""
    scale = (hi - lo) / ((1 << bits) - 1) if bits > 1 or hi - lo != 1 else 1.0
    sign = "-" if signed else "+"
    mux_part = f" {mux}" if mux else ""
    return (f" SG_ {name}{mux_part} : {start}|{bits}@0{sign} ({_num(scale)},{_num(lo)}) "
            f"[{_num(lo)}|{_num(hi)}] \"{unit}\" {receiver}\n")


def _raw(name: str, start: int, bits: int, receiver: str, mux: str = "", offset: int = 0) -> str:
    lo, hi = offset, (1 << bits) - 1 + offset
    mux_part = f" {mux}" if mux else ""
    return f" SG_ {name}{mux_part} : {start}|{bits}@0+ (1,{offset}) [{lo}|{hi}] \"\" {receiver}\n"


def _le(name: str, start: int, bits: int, receiver: str, *, scale: float = 1.0, signed: bool = False,
        unit: str = "") -> str:
    """A little-endian (Intel) signal, as in ODrive's DBC."""
    sign = "-" if signed else "+"
    return f" SG_ {name} : {start}|{bits}@1{sign} ({_num(scale)},0) [0|0] \"{unit}\" {receiver}\n"


class DbcPart:
    """What a protocol adds to the DBC: message blocks, comments, value tables / value types."""

    def __init__(self):
        self.messages: list[str] = []
        self.comments: list[str] = []
        self.values: list[str] = []


class MitProtocol:
    """MIT mode (Ben Katz / T-Motor AK / CubeMars): commands on the motor's id, replies on the host id
    with the motor id in byte 0; special frames FF..FC/FD/FE enter / exit motor mode / set zero."""

    name = "mit"
    needs_reply_field = True

    def listen_ids(self, motor) -> set[int]:
        return {motor.can_id}

    def report_ids(self, motor, bus) -> set[int]:
        return {bus.host_id}

    def check_motor(self, motor, where: str, fail) -> None:
        if motor.can_id > 0xFF:
            raise fail(f"{where}.can_id", f"= 0x{motor.can_id:03X} must fit the reply's one-byte motor id")

    def dbc(self, motors, config) -> DbcPart:
        part = DbcPart()
        for m in motors:
            r = m.model.ranges()
            part.messages.append(
                f"BO_ {m.can_id} MIT_CMD_{m.name}: 8 HOST\n"
                + _signal(f"{m.name}_cmd_position", 7, 16, *r["position"], "rad", m.name)
                + _signal(f"{m.name}_cmd_velocity", 23, 12, *r["velocity"], "rad/s", m.name)
                + _signal(f"{m.name}_cmd_kp", 27, 12, *r["kp"], "Nm/rad", m.name)
                + _signal(f"{m.name}_cmd_kd", 47, 12, *r["kd"], "Nms/rad", m.name)
                + _signal(f"{m.name}_cmd_torque", 51, 12, *r["torque"], "Nm", m.name) + "\n")
            part.comments.append(f'CM_ BO_ {m.can_id} "MIT-mode command to motor {m.name} (model {m.model.name}). '
                                 'FF FF FF FF FF FF FF FC/FD/FE on this id are the special frames enter motor '
                                 'mode / exit motor mode / set zero, not commands.";\n')
        reply = [f"BO_ {config.bus.host_id} MIT_REPLY: 8 Vector__XXX\n", _raw("motor_id", 7, 8, "HOST", mux="M")]
        for m in motors:
            r = m.model.ranges()
            mux = f"m{m.can_id}"
            reply.append(_signal(f"{m.name}_position", 15, 16, *r["position"], "rad", "HOST", mux=mux))
            reply.append(_signal(f"{m.name}_velocity", 31, 12, *r["velocity"], "rad/s", "HOST", mux=mux))
            reply.append(_signal(f"{m.name}_torque", 35, 12, *r["torque"], "Nm", "HOST", mux=mux))
            if m.model.extended_reply:
                reply.append(_raw(f"{m.name}_temperature", 55, 8, "HOST", mux=mux, offset=-40))
                reply.append(_raw(f"{m.name}_error", 63, 8, "HOST", mux=mux))
        part.messages.append("".join(reply) + "\n")
        part.comments.append(f'CM_ BO_ {config.bus.host_id} "MIT-mode reply of every motor, multiplexed by the '
                             'motor id in byte 0. Basic firmware sends 6 bytes (no temperature, error).";\n')
        for m in motors:
            if m.model.extended_reply:
                values = " ".join(f'{k} "{v}"' for k, v in MIT_ERROR_CODES.items())
                part.values.append(f"VAL_ {config.bus.host_id} {m.name}_error {values} ;\n")
        return part

    def audit(self, msg, motor, config, report, exited: set, tolerance_steps: float) -> None:
        """One frame to `motor`: special frames counted, each command inside the limits."""
        data = bytes(msg.data)
        kind = frames.special_kind(data)
        if kind is not None:
            name = frames.SPECIAL_NAMES[kind]
            report.specials[name] = report.specials.get(name, 0) + 1
            if kind == frames.EXIT_MOTOR_MODE:
                exited.add(motor.can_id)
                if report.first_exit_time is None:
                    report.first_exit_time = msg.timestamp
            elif kind == frames.ENTER_MOTOR_MODE:
                exited.discard(motor.can_id)
            return
        cmd = frames.decode_command(data, motor.model.ranges())
        if cmd is None:
            report.violations.append(f"{msg.timestamp:.6f}: {motor.name} malformed command {data.hex()}")
            return
        report.commands += 1
        r = motor.model.ranges()
        step = {f: (r[f][1] - r[f][0]) / ((1 << b) - 1) for f, b in
                (("position", 16), ("velocity", 12), ("kp", 12), ("kd", 12), ("torque", 12))}
        tol = {f: tolerance_steps * s for f, s in step.items()}
        where = f"{msg.timestamp:.6f}: {motor.name}"
        lo, hi = motor.motor_limits
        if not lo - tol["position"] <= cmd.position <= hi + tol["position"]:
            report.violations.append(f"{where} position {cmd.position:.4f} outside [{lo}, {hi}]")
        if cmd.kp > motor.kp + tol["kp"]:
            report.violations.append(f"{where} kp {cmd.kp:.3f} above {motor.kp}")
        if cmd.kd > motor.kd + tol["kd"]:
            report.violations.append(f"{where} kd {cmd.kd:.4f} above {motor.kd}")
        if abs(cmd.velocity) > tol["velocity"] + 1e-12:
            report.violations.append(f"{where} velocity {cmd.velocity:.3f} (the position loop sends 0)")
        if abs(cmd.torque) > config.loop.max_torque_feedforward + tol["torque"]:
            report.violations.append(f"{where} feed-forward torque {cmd.torque:.3f} above "
                                     f"{config.loop.max_torque_feedforward}")
        if motor.can_id in exited and cmd.kp > tol["kp"]:
            report.commands_after_exit += 1
            report.violations.append(f"{where} torque command after exit-motor-mode")


class OdriveProtocol:
    """ODrive CANSimple: every frame on node_id << 5 | cmd_id; the motor map's can_id is the node id.
    The host sends Set_Vel_Gains, Set_Pos_Gain, Set_Axis_State (8 closed loop / 1 idle) and
    Set_Input_Pos; the axis reports Get_Encoder_Estimates and Heartbeat cyclically."""

    name = "odrive_cansimple"
    needs_reply_field = False

    def listen_ids(self, motor) -> set[int]:
        return {odrive.frame_id(motor.can_id, c) for c in odrive.HOST_COMMANDS}

    def report_ids(self, motor, bus) -> set[int]:
        return {odrive.frame_id(motor.can_id, c) for c in odrive.AXIS_REPORTS}

    def check_motor(self, motor, where: str, fail) -> None:
        if motor.can_id > odrive.MAX_NODE_ID:
            raise fail(f"{where}.can_id", f"= 0x{motor.can_id:03X} is an ODrive node id, at most 0x3F")
        if motor.kd <= 0:
            raise fail(f"{where}.kd", "= 0: the drive's position gain is kp / kd, it needs kd > 0")

    def dbc(self, motors, config) -> DbcPart:
        part = DbcPart()
        for m in motors:
            n, name = m.can_id, m.name
            fid = lambda c: odrive.frame_id(n, c)  # noqa: E731
            part.messages += [
                f"BO_ {fid(odrive.HEARTBEAT)} {name}_Heartbeat: 8 {name}\n"
                + _le(f"{name}_Axis_Error", 0, 32, "HOST") + _le(f"{name}_Axis_State", 32, 8, "HOST")
                + _le(f"{name}_Motor_Error_Flag", 40, 1, "HOST") + _le(f"{name}_Encoder_Error_Flag", 48, 1, "HOST")
                + _le(f"{name}_Controller_Error_Flag", 56, 1, "HOST")
                + _le(f"{name}_Trajectory_Done_Flag", 63, 1, "HOST") + "\n",
                f"BO_ {fid(odrive.SET_AXIS_STATE)} {name}_Set_Axis_State: 8 HOST\n"
                + _le(f"{name}_Axis_Requested_State", 0, 32, name) + "\n",
                f"BO_ {fid(odrive.GET_ENCODER_ESTIMATES)} {name}_Get_Encoder_Estimates: 8 {name}\n"
                + _le(f"{name}_Pos_Estimate", 0, 32, "HOST", unit="rev")
                + _le(f"{name}_Vel_Estimate", 32, 32, "HOST", unit="rev/s") + "\n",
                f"BO_ {fid(odrive.SET_INPUT_POS)} {name}_Set_Input_Pos: 8 HOST\n"
                + _le(f"{name}_Input_Pos", 0, 32, name, unit="rev")
                + _le(f"{name}_Vel_FF", 32, 16, name, scale=0.001, signed=True, unit="rev/s")
                + _le(f"{name}_Torque_FF", 48, 16, name, scale=0.001, signed=True, unit="Nm") + "\n",
                f"BO_ {fid(odrive.SET_POS_GAIN)} {name}_Set_Pos_Gain: 8 HOST\n"
                + _le(f"{name}_Pos_Gain", 0, 32, name, unit="(rev/s)/rev") + "\n",
                f"BO_ {fid(odrive.SET_VEL_GAINS)} {name}_Set_Vel_Gains: 8 HOST\n"
                + _le(f"{name}_Vel_Gain", 0, 32, name, unit="Nm/(rev/s)")
                + _le(f"{name}_Vel_Integrator_Gain", 32, 32, name, unit="Nm/(rev/s)/s") + "\n",
            ]
            part.comments.append(f'CM_ BO_ {fid(odrive.SET_INPUT_POS)} "ODrive CANSimple: axis {name} is node '
                                 f'{n} (model {m.model.name}); ids are node_id << 5 | cmd_id.";\n')
            part.values.append(f'VAL_ {fid(odrive.SET_AXIS_STATE)} {name}_Axis_Requested_State 1 "IDLE" '
                               '8 "CLOSED_LOOP_CONTROL" ;\n')
            for message, signal in ((odrive.GET_ENCODER_ESTIMATES, "Pos_Estimate"),
                                    (odrive.GET_ENCODER_ESTIMATES, "Vel_Estimate"),
                                    (odrive.SET_INPUT_POS, "Input_Pos"), (odrive.SET_POS_GAIN, "Pos_Gain"),
                                    (odrive.SET_VEL_GAINS, "Vel_Gain"),
                                    (odrive.SET_VEL_GAINS, "Vel_Integrator_Gain")):
                part.values.append(f"SIG_VALTYPE_ {fid(message)} {name}_{signal} : 1;\n")
        return part

    def audit(self, msg, motor, config, report, exited: set, tolerance_steps: float) -> None:
        """One host frame to `motor`: state changes counted, every position inside the calibrated range,
        no feed-forward beyond the loop's limit, gains not above the motor map's, no Set_Input_Pos to
        an axis the host has idled."""
        data = bytes(msg.data)
        _, cmd = odrive.split_id(msg.arbitration_id)
        where = f"{msg.timestamp:.6f}: {motor.name}"
        gains = report.protocol_state.setdefault(motor.can_id, {"pos_gain": 0.0, "vel_gain": 0.0})
        if cmd == odrive.SET_AXIS_STATE:
            state = odrive.decode_axis_state(data)
            if state == odrive.AXIS_STATE_IDLE:
                report.specials["exit"] = report.specials.get("exit", 0) + 1
                exited.add(motor.can_id)
                if report.first_exit_time is None:
                    report.first_exit_time = msg.timestamp
            elif state == odrive.AXIS_STATE_CLOSED_LOOP_CONTROL:
                report.specials["enter"] = report.specials.get("enter", 0) + 1
                exited.discard(motor.can_id)
            else:
                report.violations.append(f"{where} requested axis state {state!r}")
            return
        if cmd in (odrive.SET_POS_GAIN, odrive.SET_VEL_GAINS):
            values = odrive.decode_gains(data)
            if values is None:
                report.violations.append(f"{where} malformed {odrive.COMMAND_NAMES[cmd]} {data.hex()}")
                return
            gains["pos_gain" if cmd == odrive.SET_POS_GAIN else "vel_gain"] = values[0]
            if cmd == odrive.SET_VEL_GAINS and values[1] != 0.0:
                report.violations.append(f"{where} velocity integrator gain {values[1]} (the loop sends 0)")
            kp, kd = odrive.seam_from_gains(gains["pos_gain"], gains["vel_gain"])
            if kp > motor.kp * (1 + 1e-6) + 1e-9:
                report.violations.append(f"{where} kp {kp:.3f} above {motor.kp}")
            if kd > motor.kd * (1 + 1e-6) + 1e-9:
                report.violations.append(f"{where} kd {kd:.4f} above {motor.kd}")
            return
        if cmd != odrive.SET_INPUT_POS:
            report.violations.append(f"{where} unexpected command 0x{cmd:02X}")
            return
        pos = odrive.decode_input_pos(data)
        if pos is None:
            report.violations.append(f"{where} malformed Set_Input_Pos {data.hex()}")
            return
        report.commands += 1
        position = pos.position * 2.0 * math.pi
        lo, hi = motor.motor_limits
        tol = 1e-6 * max(1.0, abs(lo), abs(hi))  # float32 rounding
        if not lo - tol <= position <= hi + tol:
            report.violations.append(f"{where} position {position:.4f} outside [{lo}, {hi}]")
        if abs(pos.vel_ff) > 0.0:
            report.violations.append(f"{where} velocity feed-forward {pos.vel_ff:.3f} rev/s (the loop sends 0)")
        if abs(pos.torque_ff) > config.loop.max_torque_feedforward + odrive.FEED_FORWARD_SCALE * tolerance_steps:
            report.violations.append(f"{where} feed-forward torque {pos.torque_ff:.3f} above "
                                     f"{config.loop.max_torque_feedforward}")
        if motor.can_id in exited:
            report.commands_after_exit += 1
            report.violations.append(f"{where} position command after the axis was idled")


PROTOCOLS = {p.name: p for p in (MitProtocol(), OdriveProtocol())}


def protocol_of(motor):
    return PROTOCOLS[motor.model.protocol]
