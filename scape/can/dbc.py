"""The CAN protocol of a motor map as a DBC file: each motor protocol's messages
(scape.can.motor_protocols) and the sensor board's.

``hardware/nufingers/nufingers.dbc`` is the output of :func:`render_dbc` for the shipped
``motors.yaml`` (MIT mode), ``nufingers_odrive.dbc`` for ``motors_odrive.yaml`` (ODrive CANSimple);
a test keeps them in step. Regenerate with ``python -m scape.can.dbc [motors.yaml [out.dbc]]``.
MIT and sensor-board signals are Motorola (big-endian: the start bit is the most significant bit,
numbered 8*byte + bit); ODrive's are Intel (little-endian), as in ODrive's own DBC.
"""
from __future__ import annotations

import sys
from pathlib import Path

from scape.can.frames import JOINT_RANGE, OBJECT_ANGLE_RANGE, OBJECT_FORCE_RANGE
from scape.can.motor_config import MotorConfig, load_motor_config
from scape.can.motor_protocols import MIT_ERROR_CODES, PROTOCOLS, _raw, _signal
from scape.paths import hardware_dir

ERROR_CODES = MIT_ERROR_CODES


def dbc_path(name: str = "nufingers.dbc") -> Path:
    return hardware_dir("nufingers") / name


def render_dbc(config: MotorConfig) -> str:
    """The DBC of a motor map: each protocol's messages (motor_protocols.py), then the sensor board's."""
    nodes = ["HOST", "SENSOR_BOARD"] + [m.name for m in config.motors]
    out = ['VERSION "scape-nufingers-1"\n\n', "NS_ :\n\tCM_\n\tVAL_\n\n", "BS_:\n\n",
           "BU_: " + " ".join(nodes) + "\n\n"]
    comments, values = [], []
    for name in dict.fromkeys(m.model.protocol for m in config.motors):
        part = PROTOCOLS[name].dbc([m for m in config.motors if m.model.protocol == name], config)
        out.extend(part.messages)
        comments.extend(part.comments)
        values.extend(part.values)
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
    out.extend(values)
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
