"""The Block model: gymnasium-robotics' Fetch pick-and-place, modified at load time (paper A.4).

The package's own MJCF (``gymnasium_robotics/envs/assets/fetch/pick_and_place.xml`` and its
includes) is loaded through ``mujoco.MjSpec`` and changed in memory; no XML is copied here.

=====================================  ================  ===============  =====================
item                                   Fetch             Block (paper)    where
=====================================  ================  ===============  =====================
finger links (l, r) mass               4 kg              0.4 kg           body ``mass``
finger position actuators kp           30000             250 N/m          ``gainprm``/``biasprm``
finger actuators ctrlrange             [0, 0.2] m        [-1, 1] m        ``ctrlrange``
finger slide joints armature           100               1                joint ``armature``
finger slide joints damping            1000 N s/m        20 N s/m         joint ``damping``
object-finger contacts                 condim 4 / 3      condim 6 pairs   explicit ``<pair>``
object                                 2 kg box, 2.5 cm  unchanged        (fragility 300 N)
touch sensor on the object             none              ground truth     site + ``touch``
=====================================  ================  ===============  =====================

The arm has no actuators: the gripper is welded to the mocap body ``robot0:mocap`` (as in Fetch),
which the env moves. The finger actuators are the series elasticity of the paper's stiffness law:
a position servo of stiffness kp is the passive stiffness k_max = 250 N/m.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np

FINGER_JOINTS = ("robot0:l_gripper_finger_joint", "robot0:r_gripper_finger_joint")  # [left, right]
FINGER_ACTUATORS = FINGER_JOINTS  # Fetch names each actuator after its joint
FINGER_BODIES = ("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link")
FINGER_GEOMS = FINGER_BODIES
OBJECT_JOINT = "object0:joint"
OBJECT_BODY = "object0"
OBJECT_GEOM = "object0"
OBJECT_SITE = "object0"
GRIP_SITE = "robot0:grip"
GRIPPER_BODY = "robot0:gripper_link"
MOCAP_BODY = "robot0:mocap"
TARGET_SITE = "target0"
TOUCH_SITE = "object0:touch"
TOUCH_SENSOR = "object0:touch"

FINGER_MASS = 0.4          # kg
FINGER_KP = 250.0          # N/m: the passive stiffness, k_max
FINGER_CTRLRANGE = (-1.0, 1.0)  # m
FINGER_ARMATURE = 1.0      # kg
FINGER_DAMPING = 20.0      # N s/m
PAIR_CONDIM = 6
# The touch volume covers the block's sides where the fingers press, not its bottom face on the
# table (the authors' site: a 0.066 x 0.066 x 0.04 m box at the block's centre).
TOUCH_HALF_SIZE = (0.033, 0.033, 0.02)


def fetch_asset() -> Path:
    """The pick-and-place MJCF shipped by gymnasium-robotics."""
    # Found without importing the package: its import registers dozens of envs and prints notices.
    found = importlib.util.find_spec("gymnasium_robotics")
    if found is None or not found.submodule_search_locations:
        raise ImportError("the Block task needs gymnasium-robotics==1.4.2 (pip install "
                          "gymnasium-robotics==1.4.2)")
    package = Path(list(found.submodule_search_locations)[0])
    path = package / "envs" / "assets" / "fetch" / "pick_and_place.xml"
    if not path.is_file():
        raise FileNotFoundError(f"gymnasium-robotics has no Fetch pick-and-place model at {path}")
    return path


def block_spec() -> mujoco.MjSpec:
    """The modified Fetch pick-and-place model as an ``MjSpec`` (not compiled)."""
    spec = mujoco.MjSpec.from_file(str(fetch_asset()))
    for name in FINGER_BODIES:
        spec.body(name).mass = FINGER_MASS
    for name in FINGER_JOINTS:
        joint = spec.joint(name)
        joint.armature = FINGER_ARMATURE
        joint.damping = np.array([FINGER_DAMPING]) if np.ndim(joint.damping) else FINGER_DAMPING
    for name in FINGER_ACTUATORS:
        actuator = spec.actuator(name)
        actuator.gainprm[0] = FINGER_KP
        actuator.biasprm[1] = -FINGER_KP
        actuator.ctrlrange = np.array(FINGER_CTRLRANGE)
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for geom in FINGER_GEOMS:
        pair = spec.add_pair()
        pair.name = f"{OBJECT_GEOM}-{geom}"
        pair.geomname1 = OBJECT_GEOM
        pair.geomname2 = geom
        pair.condim = PAIR_CONDIM
    site = spec.body(OBJECT_BODY).add_site()
    site.name = TOUCH_SITE
    site.type = mujoco.mjtGeom.mjGEOM_BOX
    site.size = np.array(TOUCH_HALF_SIZE)
    site.rgba = np.array([0.0, 0.0, 0.0, 0.0])
    sensor = spec.add_sensor()
    sensor.name = TOUCH_SENSOR
    sensor.type = mujoco.mjtSensor.mjSENS_TOUCH
    sensor.objtype = mujoco.mjtObj.mjOBJ_SITE
    sensor.objname = TOUCH_SITE
    return spec


def build_block_model() -> mujoco.MjModel:
    """The compiled Block model. The mocap weld holds the gripper at the mocap pose itself (zero
    relative pose; the compiler would keep the offset between their initial poses)."""
    model = block_spec().compile()
    for i in range(model.neq):
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
            model.eq_data[i, :7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # anchor, relpos, quat w
            model.eq_data[i, 7:10] = 0.0
    return model
