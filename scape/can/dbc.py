"""The NuFingers CAN protocol as a DBC file, generated from the motor map.

``hardware/nufingers/nufingers.dbc`` is the output of :func:`render_dbc` for the shipped
``motors.yaml``; a test keeps the two in step. Regenerate with ``python -m scape.can.dbc``.
Motorola (big-endian) signals: the start bit is the most significant bit, numbered 8*byte + bit.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from scape.can.motor_config import MotorConfig, load_motor_config
from scape.can.frames import JOINT_RANGE, OBJECT_ANGLE_RANGE, OBJECT_FORCE_RANGE
from scape.paths import hardware_dir

ERROR_CODES = {0: "none", 1: "over_temperature", 2: "over_current", 3: "over_voltage",
               4: "under_voltage", 5: "encoder_fault", 6: "phase_current_unbalance"}


def dbc_path() -> Path:
    return hardware_dir("nufingers") / "nufingers.dbc"


def _num(x: float) -> str:
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _signal(name: str, start: int, bits: int, lo: float, hi: float, unit: str, receiver: str,
            mux: str = "", signed: bool = False) -> str:
    scale = (hi - lo) / ((1 << bits) - 1) if bits > 1 or hi - lo != 1 else 1.0
    sign = "-" if signed else "+"
    mux_part = f" {mux}" if mux else ""
    return (f" SG_ {name}{mux_part} : {start}|{bits}@0{sign} ({_num(scale)},{_num(lo)}) "
            f"[{_num(lo)}|{_num(hi)}] \"{unit}\" {receiver}\n")


def _raw(name: str, start: int, bits: int, receiver: str, mux: str = "", offset: int = 0) -> str:
    lo, hi = offset, (1 << bits) - 1 + offset
    mux_part = f" {mux}" if mux else ""
    return (f" SG_ {name}{mux_part} : {start}|{bits}@0+ (1,{offset}) [{lo}|{hi}] \"\" {receiver}\n")


def render_dbc(config: MotorConfig) -> str:
    nodes = ["HOST", "SENSOR_BOARD"] + [m.name for m in config.motors]
    out = ['VERSION "scape-nufingers-1"\n\n', "NS_ :\n\tCM_\n\tVAL_\n\n", "BS_:\n\n",
           "BU_: " + " ".join(nodes) + "\n\n"]
    comments = []
    for m in config.motors:
        r = m.model.ranges()
        out.append(f"BO_ {m.can_id} MIT_CMD_{m.name}: 8 HOST\n")
        out.append(_signal(f"{m.name}_cmd_position", 7, 16, *r["position"], "rad", m.name))
        out.append(_signal(f"{m.name}_cmd_velocity", 23, 12, *r["velocity"], "rad/s", m.name))
        out.append(_signal(f"{m.name}_cmd_kp", 27, 12, *r["kp"], "Nm/rad", m.name))
        out.append(_signal(f"{m.name}_cmd_kd", 47, 12, *r["kd"], "Nms/rad", m.name))
        out.append(_signal(f"{m.name}_cmd_torque", 51, 12, *r["torque"], "Nm", m.name))
        out.append("\n")
        comments.append(f'CM_ BO_ {m.can_id} "MIT-mode command to motor {m.name} (model {m.model.name}). '
                        'FF FF FF FF FF FF FF FC/FD/FE on this id are the special frames enter motor '
                        'mode / exit motor mode / set zero, not commands.";\n')
    out.append(f"BO_ {config.bus.host_id} MIT_REPLY: 8 Vector__XXX\n")
    out.append(_raw("motor_id", 7, 8, "HOST", mux="M"))
    for m in config.motors:
        r = m.model.ranges()
        mux = f"m{m.can_id}"
        out.append(_signal(f"{m.name}_position", 15, 16, *r["position"], "rad", "HOST", mux=mux))
        out.append(_signal(f"{m.name}_velocity", 31, 12, *r["velocity"], "rad/s", "HOST", mux=mux))
        out.append(_signal(f"{m.name}_torque", 35, 12, *r["torque"], "Nm", "HOST", mux=mux))
        if m.model.extended_reply:
            out.append(_raw(f"{m.name}_temperature", 55, 8, "HOST", mux=mux, offset=-40))
            out.append(_raw(f"{m.name}_error", 63, 8, "HOST", mux=mux))
    out.append("\n")
    comments.append(f'CM_ BO_ {config.bus.host_id} "MIT-mode reply of every motor, multiplexed by the '
                    'motor id in byte 0. Basic firmware sends 6 bytes (no temperature, error).";\n')
    b = config.bus
    out.append(f"BO_ {b.joints_id} SENSOR_JOINTS: 8 SENSOR_BOARD\n")
    for name, start in (("q_L1", 7), ("q_L2", 9), ("q_R1", 27), ("q_R2", 45)):
        out.append(_signal(name, start, 14, *JOINT_RANGE, "rad", "HOST"))
    out.append(_raw("joints_counter", 63, 4, "HOST"))
    out.append(_raw("joints_status", 59, 4, "HOST"))
    out.append("\n")
    comments.append(f'CM_ BO_ {b.joints_id} "NuFingers sensor board: joint encoders [L1, L2, R1, R2], '
                    'every control cycle. Status bit i = encoder i faulty.";\n')
    out.append(f"BO_ {b.object_id} SENSOR_OBJECT: 6 SENSOR_BOARD\n")
    out.append(_signal("object_angle", 7, 16, *OBJECT_ANGLE_RANGE, "rad", "HOST"))
    out.append(_signal("object_force", 23, 16, *OBJECT_FORCE_RANGE, "N", "HOST"))
    out.append(_raw("object_counter", 39, 8, "HOST"))
    out.append(_raw("object_status", 47, 8, "HOST"))
    out.append("\n")
    comments.append(f'CM_ BO_ {b.object_id} "NuFingers sensor board: object angle (potentiometer) and '
                    f'force (compression positive), every {b.object_divider}th cycle. Status bit 0 '
                    'potentiometer fault, bit 1 force sensor fault, bit 2 force saturated.";\n')
    out.extend(comments)
    out.append("\n")
    for m in config.motors:
        if m.model.extended_reply:
            values = " ".join(f'{k} "{v}"' for k, v in ERROR_CODES.items())
            out.append(f"VAL_ {config.bus.host_id} {m.name}_error {values} ;\n")
    return "".join(out)


def load_dbc(path: str | Path | None = None):
    import cantools

    return cantools.database.load_file(str(path or dbc_path()), strict=True)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    config = load_motor_config(argv[0] if argv else None)
    target = Path(argv[1]) if len(argv) > 1 else dbc_path()
    target.write_text(render_dbc(config))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
