"""The Chip model: gymnasium-robotics' Shadow hand, modified at load time, plus the scene and chip.

The hand is the package's own MJCF (``gymnasium_robotics/envs/assets/hand/reach.xml`` with its
includes and meshes), loaded through ``mujoco.MjSpec`` and changed in memory as the authors'
``Chip_robot.xml`` changes it (mk37972/SCAPE); the incline, the lip, the floor and the chip are
added from the numbers of their ``Chip_scape.xml`` and ``Chip_shared.xml``. No XML is copied here.

=====================================  ================================  ======================
item                                   Shadow hand (gym)                 Chip (authors)
=====================================  ================================  ======================
hand mount                             (1, 1.25, 0.15), euler (pi/2,     (1, 1.2, 0.5), 135 deg
                                       0, pi)                            about x
forearm mass                           4 kg                              0.4 kg
wrist joints                           hinges WRJ1 (wrist), WRJ0 (palm)  slides WRJ2 (local z),
                                                                         WRJ1 (x) on the
                                                                         forearm; hinge WRJ0
                                                                         (x) on the palm
finger and thumb joints                22 hinges                         none: forefinger
                                                                         straight, the others
                                                                         in fixed curled poses
fingertip capsule ``C_ffdistal``       r 0.00705                         r 0.0205
hand-hand contact pairs, tendons,      gym's                             none; 3 position
actuators, sensors                                                       actuators, 5 sensors
grip site ``robot0:grip``              gym's ``robot0:Tch_fftip``        renamed
=====================================  ================================  ======================

The hand's collision geoms (class ``robot0:DC_Hand``: contype 1, conaffinity 0) collide with every
geom of conaffinity 1: the chip's parts, the incline, the lip and the floor. The chip's parts also
meet the fingertip and the incline through explicit pairs.

The chip is four identical parts of 0.1 kg. A part is a quarter of a solid of revolution: a disc
of radius 4 and height 2 (mesh units) hollowed from below by a cone (radius 3 at the bottom, 1 at
height 1) under a flat ceiling at height 1, its axis at (4, 4) in the mesh frame, scaled by
(0.01, 0.01, 0.02) m; the mesh is built here from those numbers (the authors' part: 88 vertices,
172 triangles, arcs of 22, 19 and 19 segments). MuJoCo collides each part through its convex hull.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np

# --------------------------------------------------------------------------------------- names
WRIST_SLIDES = ("robot0:WRJ2", "robot0:WRJ1")        # down the incline, along x
WRIST_HINGE = "robot0:WRJ0"
SLIDE_ACTUATORS = ("robot0:A_WRJ2", "robot0:A_WRJ1")
HINGE_ACTUATOR = "robot0:A_WRJ0"
FINGERTIP_GEOM = "robot0:C_ffdistal"
INCLINE_GEOM = "wall1"
LIP_GEOM = "wall0"
FLOOR_GEOM = "floor0"
GRIP_SITE = "robot0:grip"
OBJECT_BODY = "object0"
OBJECT_JOINT = "object0:joint"
TARGET_BODY, TARGET_SITE = "target", "target0"
TOUCH_SITE = "objectfrc"
TOUCH_SENSOR = "object_frc"
PART_GEOMS = ("object", "object_1", "object_2", "object_3")
PART_MESH = "robot0:chip"
PART_MATERIALS = ("chip", "chip_broken")   # drawn intact, crushed

UP_SLOPE = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)    # t: up the incline
NORMAL = np.array([0.0, -1.0, 1.0]) / np.sqrt(2.0)     # n: the incline's top normal

# ------------------------------------------------------------------------------------ the hand
HAND_MOUNT = "robot0:hand mount"
FOREARM, PALM = "robot0:forearm", "robot0:palm"
MOUNT_POS = (1.0, 1.2, 0.5)
MOUNT_ANGLE_X = 2.35619            # rad about world x: local z points down the incline
FOREARM_MASS = 0.4                 # kg (gym: 4)
FINGERTIP_RADIUS = 0.0205          # m (gym: 0.00705)
GYM_GRIP_SITE = "robot0:Tch_fftip"
REACH_SITES_BODY = "floor0"        # the reach task's target and finger sites (gym)
# name, type, axis, range, damping, armature, body; class defaults: frictionloss 0.001, margin 0.01
WRIST_JOINTS = (
    ("robot0:WRJ2", "slide", (0.0, 0.0, 1.0), (-0.5, 0.5), 35.0, 0.001, FOREARM),
    ("robot0:WRJ1", "slide", (1.0, 0.0, 0.0), (-0.5, 0.5), 35.0, 0.005, FOREARM),
    ("robot0:WRJ0", "hinge", (1.0, 0.0, 0.0), (0.0, 1.0), 1.0, 0.001, PALM),
)
JOINT_FRICTIONLOSS = 0.001
JOINT_MARGIN = 0.01
# name, joint, kp, ctrlrange
WRIST_ACTUATORS = (("robot0:A_WRJ2", "robot0:WRJ2", 500.0, (-0.5, 0.5)),
                   ("robot0:A_WRJ1", "robot0:WRJ1", 500.0, (-0.5, 0.5)),
                   ("robot0:A_WRJ0", "robot0:WRJ0", 50.0, (-1.0, 1.0)))
# The fixed finger poses: each body turned about its local x by the angle (rad) from gym's pose
# (the angles of the authors' body quaternions: the middle, ring and little finger curled at their
# three flexion joints, the thumb folded); the thumb base turned about its local y instead.
_CURL = np.pi / 2.0
FINGER_CURLS = {f"robot0:{finger}{link}": _CURL
                for finger in ("mf", "rf", "lf") for link in ("proximal", "middle", "distal")}
FINGER_CURLS |= {"robot0:thproximal": 2.0 * np.arctan2(0.807, 0.607),
                 "robot0:thhub": 2.0 * np.arctan2(0.507, 0.907),
                 "robot0:thdistal": 2.0 * np.arctan2(0.107, 0.907)}
THUMB_BASE, THUMB_BASE_ANGLE_Y = "robot0:thbase", 2.5     # rad about y (gym: 0.785)

# ----------------------------------------------------------------------------------- the scene
FLOOR_POS = (1.0, 1.0, -1.11)
INCLINE = dict(pos=(1.0, 0.9, 0.0), quat=(0.0, 0.0, -0.3826834, 0.9238795), size=(0.3, 0.4, 0.01))
LIP_BODY_POS = (1.0, 0.7, -0.15)
LIP = dict(pos=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.3826834, 0.9238795), size=(0.3, 0.03, 0.05))
SCENE_CONDIM = 3
CHIP_POS = (1.015, 0.77, -0.08)
CHIP_QUAT = (0.0, 0.0, 1.0, 1.0)          # normalised by the compiler
PART_MASS = 0.1                           # kg, each of four
PART_CONDIM = 4
_R = 0.02828427124
PART_POSES = (((0.04, _R, _R), (0.0, 0.0, -0.3826834, 0.9238795)),
              ((0.04, -_R, -_R), (0.6532815, 0.2705981, -0.2705981, 0.6532815)),
              ((-0.04, -_R, -_R), (0.9238795, 0.3826834, 0.0, 0.0)),
              ((-0.04, _R, _R), (0.6532815, 0.2705981, 0.2705981, -0.6532815)))
TOUCH_SITE_POSE = ((0.0, -0.015, 0.015), (0.0, 0.0, -0.3826834, 0.9238795))
TOUCH_SITE_SIZE = (0.041, 0.0225)         # cylinder radius, half-height (m)
FINGERTIP_PAIR_CONDIM = 6                 # pair defaults otherwise (friction 1, solref 0.02)
INCLINE_PAIR_CONDIM = 4
INCLINE_FRICTION = (0.3, 0.3, 0.005, 0.0001, 0.0001)   # tangential 0.3, the pair defaults after
LIGHT_POS = (0.0, 1.0, 4.0)

# ----------------------------------------------------------------------------- the chip's part
PART_SCALE = (0.01, 0.01, 0.02)   # m per mesh unit
PART_AXIS = (4.0, 4.0)            # the axis of revolution in the mesh frame (mesh units)
PART_OUTER_RADIUS = 4.0
PART_HEIGHT = 2.0
PART_HOLLOW = (3.0, 1.0, 1.0)     # the cone's bottom radius, its top radius, its height
PART_SEGMENTS = (22, 19, 19)      # outer arc, cone bottom arc, cone top arc


def hand_asset() -> Path:
    """The Shadow hand reach MJCF shipped by gymnasium-robotics."""
    found = importlib.util.find_spec("gymnasium_robotics")
    if found is None or not found.submodule_search_locations:
        raise ImportError("the Chip task needs gymnasium-robotics==1.4.2 (pip install "
                          "gymnasium-robotics==1.4.2)")
    path = Path(list(found.submodule_search_locations)[0]) / "envs" / "assets" / "hand" / "reach.xml"
    if not path.is_file():
        raise FileNotFoundError(f"gymnasium-robotics has no Shadow hand model at {path}")
    return path


def part_mesh() -> tuple[np.ndarray, np.ndarray]:
    """Vertices (mesh units) and outward-wound triangles of one chip part.

    The profile (radius from the axis, height) is the polygon (0, 2) (4, 2) (4, 0) (3, 0) (1, 1)
    (0, 1), turned through the quarter from the mesh's -x to its +y direction about ``PART_AXIS``.
    """
    cx, cy = PART_AXIS
    n_out, n_bottom, n_top = PART_SEGMENTS
    r_bottom, r_top, h_cone = PART_HOLLOW

    def arc(radius: float, segments: int, z: float) -> list[tuple[float, float, float]]:
        angles = np.linspace(np.pi, np.pi / 2.0, segments + 1)
        return [(cx + radius * np.cos(a), cy + radius * np.sin(a), z) for a in angles]

    vertices: list[tuple[float, float, float]] = []

    def add(points: list[tuple[float, float, float]]) -> list[int]:
        vertices.extend(points)
        return list(range(len(vertices) - len(points), len(vertices)))

    outer_low = add(arc(PART_OUTER_RADIUS, n_out, 0.0))
    outer_high = add(arc(PART_OUTER_RADIUS, n_out, PART_HEIGHT))
    bottom = add(arc(r_bottom, n_bottom, 0.0))
    top = add(arc(r_top, n_top, h_cone))
    (axis_high,) = add([(cx, cy, PART_HEIGHT)])
    (axis_low,) = add([(cx, cy, h_cone)])
    faces: list[tuple[int, int, int]] = []
    for i in range(n_out):   # outer wall and top face
        faces += [(outer_low[i], outer_high[i], outer_high[i + 1]),
                  (outer_low[i], outer_high[i + 1], outer_low[i + 1]),
                  (axis_high, outer_high[i + 1], outer_high[i])]
    faces += _arc_strip(outer_low, bottom)     # bottom ring, facing -z
    faces += _arc_strip(bottom, top)           # the hollow's cone, facing the axis
    faces += [(axis_low, top[i], top[i + 1]) for i in range(n_top)]   # its ceiling, facing -z
    for end, flip in ((0, False), (-1, True)):          # the two flat ends of the quarter
        # fanned from the outer top corner (the profile is not convex at the cone's top)
        ring = [outer_high[end], outer_low[end], bottom[end], top[end], axis_low, axis_high]
        fan = [(ring[0], ring[k], ring[k + 1]) for k in range(1, len(ring) - 1)]
        faces += [(a, c, b) for a, b, c in fan] if flip else fan
    return np.array(vertices), np.array(faces, dtype=np.int32)


def _arc_strip(a: list[int], b: list[int]) -> list[tuple[int, int, int]]:
    """Triangles between two arcs of (possibly) different segment counts, both running the same
    way: the next vertex is taken from the arc that lags behind in its fraction of the way."""
    faces, i, j = [], 0, 0
    while i < len(a) - 1 or j < len(b) - 1:
        a_lags = i < len(a) - 1 and (i + 1) / (len(a) - 1) <= (j + 1) / (len(b) - 1)
        if j == len(b) - 1 or a_lags:
            faces.append((a[i], a[i + 1], b[j]))
            i += 1
        else:
            faces.append((a[i], b[j + 1], b[j]))
            j += 1
    return faces


def _orient(element, quat: np.ndarray) -> None:
    """Gives a body, geom or site the quaternion ``quat`` (w, x, y, z), replacing any alternative
    orientation (euler, axis-angle) the file gave it."""
    element.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    element.quat = np.asarray(quat, dtype=float)


def _about(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array(axis, dtype=float), angle)
    return quat


def _strip_gym_hand(spec: mujoco.MjSpec) -> None:
    """Deletes what the authors' hand does not have: gym's tendons, actuators, sensors, hand-hand
    pairs, every hand joint, and the reach task's sites."""
    for element in [*spec.sensors, *spec.actuators, *spec.tendons, *spec.pairs, *spec.excludes,
                    *spec.equalities]:
        spec.delete(element)
    for joint in list(spec.joints):
        spec.delete(joint)
    spec.delete(spec.body(REACH_SITES_BODY))


def _modify_hand(spec: mujoco.MjSpec) -> None:
    """The authors' changes to gym's hand: mount, masses, fixed finger poses, fingertip, grip site."""
    mount = spec.body(HAND_MOUNT)
    mount.pos = np.array(MOUNT_POS)
    _orient(mount, _about((1.0, 0.0, 0.0), MOUNT_ANGLE_X))
    spec.body(FOREARM).mass = FOREARM_MASS
    for body, angle in FINGER_CURLS.items():
        _orient(spec.body(body), _about((1.0, 0.0, 0.0), angle))
    _orient(spec.body(THUMB_BASE), _about((0.0, 1.0, 0.0), THUMB_BASE_ANGLE_Y))
    spec.geom(FINGERTIP_GEOM).size[0] = FINGERTIP_RADIUS
    spec.site(GYM_GRIP_SITE).name = GRIP_SITE


def _add_wrist(spec: mujoco.MjSpec) -> None:
    """The wrist's two slides and hinge and their position actuators."""
    for name, kind, axis, limits, damping, armature, body in WRIST_JOINTS:
        joint = spec.body(body).add_joint()
        joint.name = name
        joint.type = mujoco.mjtJoint.mjJNT_SLIDE if kind == "slide" else mujoco.mjtJoint.mjJNT_HINGE
        joint.axis = np.array(axis)
        joint.range = np.array(limits)
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.damping = damping
        joint.armature = armature
        joint.frictionloss = JOINT_FRICTIONLOSS
        joint.margin = JOINT_MARGIN
    for name, joint, kp, ctrlrange in WRIST_ACTUATORS:
        actuator = spec.add_actuator()
        actuator.name = name
        actuator.target = joint
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_position(kp=kp)
        actuator.ctrlrange = np.array(ctrlrange)
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_box(parent, name: str, pos, quat, size, material: str) -> None:
    geom = parent.add_geom()
    geom.name, geom.type = name, mujoco.mjtGeom.mjGEOM_BOX
    geom.pos, geom.size = np.array(pos), np.array(size)
    _orient(geom, quat)
    geom.condim = SCENE_CONDIM
    geom.material = material


def _add_scene(spec: mujoco.MjSpec) -> None:
    """The floor, the incline, the lip and the goal marker; the authors' light and dull collision
    material (visual only)."""
    spec.geom(FLOOR_GEOM).pos = np.array(FLOOR_POS)
    _add_box(spec.worldbody, INCLINE_GEOM, material="robot0:MatColl", **INCLINE)
    basket = spec.worldbody.add_body()
    basket.name, basket.pos = "basket", np.array(LIP_BODY_POS)
    _add_box(basket, LIP_GEOM, material="robot0:MatColl", **LIP)
    # the goal marker's body is moved by the env (world sites are not re-posed by mj_kinematics)
    marker = spec.worldbody.add_body()
    marker.name = TARGET_BODY
    target = marker.add_site()
    target.name, target.type = TARGET_SITE, mujoco.mjtGeom.mjGEOM_SPHERE
    target.size, target.rgba = np.array([0.015, 0.015, 0.015]), np.array([1.0, 0.0, 0.0, 1.0])
    spec.light("light0").pos = np.array(LIGHT_POS)
    spec.material("robot0:MatColl").reflectance = 0.0   # the authors' (gym: 0.5)


def _add_chip(spec: mujoco.MjSpec) -> None:
    """The chip: its part mesh, its body with the four parts, its sites and free joint, its pairs."""
    vertices, faces = part_mesh()
    mesh = spec.add_mesh()
    mesh.name = PART_MESH
    mesh.uservert = vertices.ravel()
    mesh.userface = faces.ravel()
    mesh.scale = np.array(PART_SCALE)
    for name, rgba in zip(PART_MATERIALS, ((0.95, 0.8, 0.3, 1.0), (0.8, 0.2, 0.2, 1.0))):
        material = spec.add_material()
        material.name, material.rgba = name, np.array(rgba)
    chip = spec.worldbody.add_body()
    chip.name, chip.pos, chip.quat = OBJECT_BODY, np.array(CHIP_POS), np.array(CHIP_QUAT)
    for name, (pos, quat) in zip(PART_GEOMS, PART_POSES):
        geom = chip.add_geom()
        geom.name, geom.type, geom.meshname = name, mujoco.mjtGeom.mjGEOM_MESH, PART_MESH
        geom.pos, geom.quat = np.array(pos), np.array(quat)
        geom.mass, geom.condim, geom.material = PART_MASS, PART_CONDIM, PART_MATERIALS[0]
    _add_chip_sites(chip)
    chip.add_freejoint().name = OBJECT_JOINT
    for part in PART_GEOMS:
        _add_pair(spec, FINGERTIP_GEOM, part, FINGERTIP_PAIR_CONDIM)
    for part in PART_GEOMS:
        _add_pair(spec, INCLINE_GEOM, part, INCLINE_PAIR_CONDIM, INCLINE_FRICTION)


def _add_chip_sites(chip) -> None:
    """The chip's origin site and the touch volume of the ground-truth force."""
    origin = chip.add_site()
    origin.name, origin.size, origin.rgba = OBJECT_BODY, np.array([0.01, 0.01, 0.01]), np.zeros(4)
    touch = chip.add_site()
    touch.name, touch.type = TOUCH_SITE, mujoco.mjtGeom.mjGEOM_CYLINDER
    touch.pos, touch.quat = (np.array(v) for v in TOUCH_SITE_POSE)
    touch.size, touch.rgba = np.array([*TOUCH_SITE_SIZE, 0.0]), np.zeros(4)


def _add_pair(spec: mujoco.MjSpec, geom1: str, geom2: str, condim: int,
              friction: tuple[float, ...] | None = None) -> None:
    pair = spec.add_pair()
    pair.name, pair.geomname1, pair.geomname2, pair.condim = f"{geom1}-{geom2}", geom1, geom2, condim
    if friction is not None:
        pair.friction = np.array(friction)


def _add_sensors(spec: mujoco.MjSpec) -> None:
    """Joint positions of the wrist (WRJ2, WRJ1, WRJ0), touch on the grip site and on the chip."""
    for joint in (name for name, *_ in WRIST_JOINTS):
        _add_sensor(spec, f"robot0:Sjp_{joint.split(':')[1]}", mujoco.mjtSensor.mjSENS_JOINTPOS,
                    mujoco.mjtObj.mjOBJ_JOINT, joint)
    _add_sensor(spec, "robot0:ST_Tch_fftip", mujoco.mjtSensor.mjSENS_TOUCH, mujoco.mjtObj.mjOBJ_SITE,
                GRIP_SITE)
    _add_sensor(spec, TOUCH_SENSOR, mujoco.mjtSensor.mjSENS_TOUCH, mujoco.mjtObj.mjOBJ_SITE, TOUCH_SITE)


def _add_sensor(spec: mujoco.MjSpec, name: str, kind, objtype, objname: str) -> None:
    sensor = spec.add_sensor()
    sensor.name, sensor.type, sensor.objtype, sensor.objname = name, kind, objtype, objname


def chip_spec() -> mujoco.MjSpec:
    """The Chip model as an ``MjSpec`` (not compiled)."""
    spec = mujoco.MjSpec.from_file(str(hand_asset()))
    spec.modelname = "scape_chip"
    _strip_gym_hand(spec)
    _modify_hand(spec)
    _add_wrist(spec)
    _add_scene(spec)
    _add_chip(spec)
    _add_sensors(spec)
    return spec


def build_chip_model() -> mujoco.MjModel:
    """The compiled Chip model."""
    return chip_spec().compile()


def incline_height(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray) -> float:
    """Signed distance (m) of a world point above the incline's top surface."""
    geom = model.geom(INCLINE_GEOM).id
    top = data.geom_xpos[geom] + NORMAL * float(model.geom_size[geom][2])
    return float(np.dot(np.asarray(point) - top, NORMAL))
