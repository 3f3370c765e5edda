"""The Chip model: ``sim/chip/chip.xml`` (scene and hand) plus the chip, built through ``mujoco.MjSpec``.

The chip is four curved parts of 0.1 kg (0.4 kg in all). Each part is a quarter of a flat ring
(inner radius 3 cm, outer radius 4 cm) extruded by 4 cm; the mesh is built here from those numbers
(21 arc segments: 88 vertices, 172 triangles, as the authors' part). Here the four parts form one
flat ring lying on the incline (8 cm across, 4 cm thick, the extrusion along the incline's normal);
collisions use each part's convex hull, so the ring's opening is a square 4.2 cm across, which
catches the fingertip pressing from above. The authors' part poses (their Chip_scape.xml) assemble
the parts differently; docs/chip_env.md says how and why this model does not follow them.

=====================================  =====================================================
item                                   value (authors' Chip_scape.xml unless said)
=====================================  =====================================================
wrist slides WRJ2 (down the incline),  range +-0.5 m, damping 35, armature 0.001 / 0.005,
WRJ1 (along x)                         position actuators kp 500, ctrlrange +-0.5
wrist hinge WRJ0 (about x)             range [0, 1] rad, damping 1, armature 0.001,
                                       position actuator kp 50 N m/rad (= k_max), ctrlrange +-1
joint defaults                         frictionloss 0.001, margin 0.01
hand                                   primitive geoms (no Shadow-hand meshes); fingertip
                                       capsule r 0.0205, half-length 0.012, condim 4
chip parts                             4 meshes of 0.1 kg, condim 4
chip - fingertip                       explicit pairs, condim 6, pair default friction (1),
                                       solref 0.004 (this model; default 0.02)
chip - incline                         explicit pairs, condim 4, friction 0.3, solref 0.004
chip - lip, floor                      dynamic contacts (contype/conaffinity 2)
ground truth                           touch sensor ``objectfrc`` (the authors' cylinder,
                                       r 0.041, half-height 0.0225, here centred on the
                                       chip's top face)
=====================================  =====================================================
"""
from __future__ import annotations

import mujoco
import numpy as np

from scape.paths import sim_dir

WRIST_SLIDES = ("WRJ2", "WRJ1")        # down the incline, along x
WRIST_HINGE = "WRJ0"
SLIDE_ACTUATORS = ("A_WRJ2", "A_WRJ1")
HINGE_ACTUATOR = "A_WRJ0"
FINGERTIP_GEOM = "C_ffdistal"
INCLINE_GEOM = "wall1"
LIP_GEOM = "wall0"
GRIP_SITE = "robot0:grip"
OBJECT_BODY = "object0"
OBJECT_JOINT = "object0:joint"
TARGET_SITE = "target0"
TOUCH_SENSOR = "objectfrc"

UP_SLOPE = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)    # t: up the incline
NORMAL = np.array([0.0, -1.0, 1.0]) / np.sqrt(2.0)     # n: the incline's top normal

PART_MASS = 0.1          # kg, each of four
PART_INNER_RADIUS = 0.03  # m
PART_OUTER_RADIUS = 0.04  # m
PART_THICKNESS = 0.04     # m, along the extrusion
PART_SEGMENTS = 21        # arc segments: 88 vertices, 172 triangles
# The four parts make a flat ring (the chip's frame: z along the incline normal, origin at the
# centre of the top face): part i turned by 45 + i x 90 degrees about z (so that the chords of the
# parts' convex hulls face +-x and +-y), its extrusion below the origin.
PART_POSES = tuple(((0.0, 0.0, -PART_THICKNESS),
                    (np.cos((2 * i + 1) * np.pi / 8), 0.0, 0.0, np.sin((2 * i + 1) * np.pi / 8)))
                   for i in range(4))
PART_CONDIM = 4
FINGERTIP_PAIR_CONDIM = 6
INCLINE_PAIR_CONDIM = 4
INCLINE_FRICTION = (0.3, 0.3, 0.005, 0.0001, 0.0001)   # tangential 0.3, MuJoCo's default others
# The pairs' contact time constant: two physics steps (MuJoCo's lower bound) instead of the default
# 0.02 s, under which the 0.4 kg chip pressed with hundreds of newtons sinks centimetres into the
# fingertip and the incline.
PAIR_SOLREF = (0.004, 1.0)
CHIP_CONTYPE = 2          # the chip meets the lip and the floor dynamically, the rest by pairs


def quarter_annulus(inner: float = PART_INNER_RADIUS, outer: float = PART_OUTER_RADIUS,
                    thickness: float = PART_THICKNESS, segments: int = PART_SEGMENTS
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m) and outward-wound triangles of a quarter ring extruded along z."""
    angles = np.linspace(0.0, np.pi / 2.0, segments + 1)
    ring = segments + 1
    vertices = np.array([(r * np.cos(a), r * np.sin(a), z)
                         for z in (0.0, thickness) for r in (inner, outer) for a in angles])

    def v(layer: int, radius: int, i: int) -> int:
        return layer * 2 * ring + radius * ring + i

    faces = []
    for i in range(segments):
        faces += [(v(0, 1, i), v(0, 1, i + 1), v(1, 1, i + 1)), (v(0, 1, i), v(1, 1, i + 1), v(1, 1, i)),
                  (v(0, 0, i), v(1, 0, i + 1), v(0, 0, i + 1)), (v(0, 0, i), v(1, 0, i), v(1, 0, i + 1)),
                  (v(0, 0, i), v(0, 1, i + 1), v(0, 0, i + 1)), (v(0, 0, i), v(0, 1, i), v(0, 1, i + 1)),
                  (v(1, 0, i), v(1, 0, i + 1), v(1, 1, i + 1)), (v(1, 0, i), v(1, 1, i + 1), v(1, 1, i))]
    for i, flip in ((0, False), (segments, True)):
        ends = [(v(0, 0, i), v(1, 1, i), v(0, 1, i)), (v(0, 0, i), v(1, 0, i), v(1, 1, i))]
        faces += [(a, c, b) for a, b, c in ends] if flip else ends
    return vertices, np.array(faces, dtype=np.int32)


def chip_spec() -> mujoco.MjSpec:
    """The Chip model as an ``MjSpec`` (not compiled): the scene file plus the chip's parts and pairs."""
    spec = mujoco.MjSpec.from_file(str(sim_dir("chip") / "chip.xml"))
    vertices, faces = quarter_annulus()
    mesh = spec.add_mesh()
    mesh.name = "chip_part"
    mesh.uservert = vertices.ravel()
    mesh.userface = faces.ravel()
    chip = spec.body(OBJECT_BODY)
    material = "chip"
    for i, (pos, quat) in enumerate(PART_POSES):
        geom = chip.add_geom()
        geom.name = f"object0:part{i}"
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = mesh.name
        geom.pos, geom.quat = np.array(pos), np.array(quat)
        geom.mass = PART_MASS
        geom.condim = PART_CONDIM
        geom.contype = CHIP_CONTYPE
        geom.conaffinity = CHIP_CONTYPE
        geom.material = material
        for other, condim, friction in ((FINGERTIP_GEOM, FINGERTIP_PAIR_CONDIM, None),
                                        (INCLINE_GEOM, INCLINE_PAIR_CONDIM, INCLINE_FRICTION)):
            pair = spec.add_pair()
            pair.name = f"{other}-part{i}"
            pair.geomname1 = other
            pair.geomname2 = geom.name
            pair.condim = condim
            pair.solref = np.array(PAIR_SOLREF)
            if friction is not None:
                pair.friction = np.array(friction)
    return spec


def part_geom_names() -> tuple[str, ...]:
    return tuple(f"object0:part{i}" for i in range(len(PART_POSES)))


def build_chip_model() -> mujoco.MjModel:
    """The compiled Chip model."""
    return chip_spec().compile()


def incline_height(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray) -> float:
    """Signed distance (m) of a world point above the incline's top surface."""
    geom = model.geom(INCLINE_GEOM).id
    top = data.geom_xpos[geom] + NORMAL * float(model.geom_size[geom][2])
    return float(np.dot(np.asarray(point) - top, NORMAL))
