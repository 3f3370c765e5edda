"""``scape/Block-v0``: a Fetch gripper picks a fragile 2 kg block and carries it to a goal in the air.

The model is gymnasium-robotics' Fetch pick-and-place, modified as the paper's appendix says
(``scape.tasks.block.model``). Per policy step (dt = 0.04 s) Python moves the arm's mocap target
and sets the fingers' set-point; the C++ loop (``scape._core.MujocoSimulation``) then runs the
C++ ``StiffnessController`` and ``mj_step`` 20 times (500 Hz), the GIL released. The controller's
task map for Block is the two finger slide joints (both in the grasp direction), so the same
stiffness law, limits, force estimate and 0.05 s filter serve Block and NuFingers.

docs/block_env.md holds the observation table, the reward, the uncertainties and the deviations.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from scape import _core
from scape.tasks.block import model as block_model
from scape.tasks.scene_view import FreeCamera, SceneView
from scape.tasks.task_env import (FORCE_ESTIMATES, TaskEnv, require_choice, require_non_negative,
                                  require_positive)
from scape.tasks.uncertainties import Uncertainties

ENV_ID = "scape/Block-v0"
ENV_VERSION = 0
CAMERA = FreeCamera(lookat=(1.3, 0.75, 0.55), distance=1.0, azimuth=150.0, elevation=-20.0)

K_MAX = block_model.FINGER_KP    # N/m: the passive stiffness of the finger servos
K_LIM_MIN = K_MAX / 25.0         # the paper's lower bound of k_lim (the authors' code: 10, the same)
FORCE_SCALE = 4.0 * K_MAX        # observation: F / (4 k_max), the authors' F / 1000
MOCAP_STEP = 0.05                # m of arm motion per unit action
PHYSICS_STEPS = 20               # per policy step: 20 x 0.002 s = 0.04 s
POSITION_NOISE = 0.01            # m, U(-1, 1) cm on each coordinate of the observed object
KICK_SPEED = 0.5                 # m/s, U(-0.5, 0.5) added to the object's velocity
KICK_DISTANCE = 0.03             # m: kicked while the (observed) object is this close to the grip
GOAL_RANGE = 0.15                # m: object and goal xy within +-0.15 of the initial grip
OBJECT_MIN_DISTANCE = 0.1        # m: the object starts at least this far from the grip (xy)
GOAL_HEIGHT = 0.45               # m: goal z = table height + U(0, 0.45): always in the air
GRIPPER_QUAT = np.array([1.0, 0.0, 1.0, 0.0]) / math.sqrt(2.0)  # gripper pointing down
KICK_AXES = {"x": 0, "y": 1}
_QUAT_OFFSET = np.array([1.0, 0.0, 1.0, 0.0])  # Fetch's mocap quaternion update

OBSERVATION_LABELS: tuple[str, ...] = (
    "grip_x", "grip_y", "grip_z", "obj-grip_x", "obj-grip_y", "obj-grip_z", "q_l", "q_r",
    "goal-obj_x", "goal-obj_y", "goal-obj_z", "F_l/(4k_max)", "F_r/(4k_max)", "k/k_max",
    "k_lim/k_max",
)


def block_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray, force_est: np.ndarray,
                 distance_threshold: float, force_weight: float) -> np.ndarray:
    """R = r_task + r_safety (paper A.2), vectorised: r_task = 0 where the object is within
    ``distance_threshold`` of the goal, else -1; r_safety = -force_weight ||F_est|| (N).
    (The norms are np.linalg.norm(axis=-1)'s arithmetic, without its overhead.)"""
    error = np.asarray(achieved_goal)[..., :3] - np.asarray(desired_goal)[..., :3]
    distance = np.sqrt(np.add.reduce(error * error, axis=-1))
    r_task = -(distance >= distance_threshold).astype(np.float64)
    force = np.asarray(force_est, dtype=np.float64)
    return r_task - force_weight * np.sqrt(np.add.reduce(force * force, axis=-1))


def authors_block_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray,
                         distance_threshold: float) -> np.ndarray:
    """The authors' reward with the forces inside the goal (their fetch_env.py): the goal's last two
    entries (zero) are relabelled by HER like the rest, and only squeezing counts."""
    ag, g = np.asarray(achieved_goal), np.asarray(desired_goal)
    distance = np.linalg.norm(ag[..., :3] - g[..., :3], axis=-1)
    fragile = np.linalg.norm(np.minimum(ag[..., 3:5] - g[..., 3:5], 0.0), axis=-1)
    return -(distance >= distance_threshold).astype(np.float64) - 2.0 * fragile


class BlockEnv(TaskEnv):
    """Goal-conditioned fragile pick-and-place with the Fetch gripper.

    Args:
        control: ``"stiffness"`` (action ``[dx, dy, dz, g, a_k, a_klim]``) or ``"position"``
            (``[dx, dy, dz, g]``, k = k_lim = k_max).
        uncertainties: True/False for all, or a mapping / ``Uncertainties`` per kind (paper A.3:
            object position noise, velocity kick near the gripper, control failure).
        distance_threshold: goal distance d (m), paper 5 cm.
        force_weight: alpha of r_safety (per N), paper 2e-3.
        fragility_threshold: the block breaks when the estimated finger forces squeeze it with
            more than this (N, on their sum; paper 300 N).
        kick_axis: world axis of the velocity kick, ``"x"`` (paper A.3) or ``"y"`` (authors' code).
        goal_includes_force: False (paper): the goal is the object position and the penalty reads
            the force estimate from ``info``, so HER never relabels force. True (authors' code,
            their fetch_env.py): achieved goal = [object, F_l, F_r scaled], desired goal =
            [goal, 0, 0], reward = the authors' formula.
        force_estimate: what the C++ law's force estimate reads (``ControllerConfig.force_estimate``):
            ``"deflection"`` (default): the servo spring's deflection after the joint-limit rule,
            about 0 N for fingers resting on their limit; ``"commanded"`` (the authors' code): the
            spring force the law commands, k (x_d - q) per finger, also at a limit (a full close
            on nothing at k = k_max reads about -250 N per finger).
        render_mode: None or ``"rgb_array"``.
    """

    env_version = ENV_VERSION   # written into demonstration files; checked when they load

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    reward_info_shapes = {"force_est": (2,)}
    step_draws = 5     # [control failure, noise x, y, z, kick]
    action_names = ("dx", "dy", "dz", "g", "a_k", "a_klim")

    def __init__(self, control: str = "stiffness",
                 uncertainties: bool | Mapping[str, bool] | Uncertainties = True,
                 distance_threshold: float = 0.05, force_weight: float = 2e-3,
                 fragility_threshold: float = 300.0, kick_axis: str = "x",
                 goal_includes_force: bool = False, force_estimate: str = "deflection",
                 render_mode: str | None = None,
                 render_size: tuple[int, int] = (480, 640)) -> None:
        super().__init__()
        self._init_task(control, uncertainties, render_mode)
        if kick_axis not in KICK_AXES:
            raise ValueError(f"kick_axis must be one of {sorted(KICK_AXES)}, got {kick_axis!r}")
        self.distance_threshold = require_positive("distance_threshold", distance_threshold)
        self.fragility_threshold = require_positive("fragility_threshold", fragility_threshold)
        self.force_weight = require_non_negative("force_weight", force_weight)
        self.kick_axis = kick_axis
        self.goal_includes_force = bool(goal_includes_force)
        self.force_estimate = require_choice("force_estimate", force_estimate, FORCE_ESTIMATES)

        self.model = block_model.build_block_model()
        self._view = SceneView(self.model, render_size, CAMERA)
        self.data = mujoco.MjData(self.model)
        self.dt = PHYSICS_STEPS * float(self.model.opt.timestep)
        self._ids()
        self.controller = _core.StiffnessController(self._controller_config())
        self.k_max = float(self.controller.k_max)
        self._init_stiffness_command()
        self.simulation = _core.MujocoSimulation(
            self.model, self.data, self.controller, joint_names=list(block_model.FINGER_JOINTS),
            actuator_names=list(block_model.FINGER_ACTUATORS), actuator_scale=1.0,
            physics_steps_per_cycle=1, force_sensor=block_model.TOUCH_SENSOR,
            force_filter_tau=0.05, kinematics_after_step=True)
        self._settle()

        n_action = 6 if self.stiffness else 4
        self.action_labels = self.action_names[:n_action]
        self.observation_labels = OBSERVATION_LABELS if self.stiffness else OBSERVATION_LABELS[:13]
        self.goal_labels = ("x", "y", "z") + (("F_l", "F_r") if self.goal_includes_force else ())
        self._init_spaces(len(self.observation_labels), len(self.goal_labels), n_action)
        self.goal = np.zeros(3)
        self._last_applied = (0.0, K_MAX, K_MAX)   # the finger part (g, k, k_lim) last applied

    # ----------------------------------------------------------------------------------- set-up
    def _ids(self) -> None:
        m = self.model
        self._object_qpos = int(m.jnt_qposadr[m.joint(block_model.OBJECT_JOINT).id])
        self._object_dof = int(m.jnt_dofadr[m.joint(block_model.OBJECT_JOINT).id])
        self._finger_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in block_model.FINGER_JOINTS])
        self._grip_site = m.site(block_model.GRIP_SITE).id
        self._object_site = m.site(block_model.OBJECT_SITE).id
        self._target_site = m.site(block_model.TARGET_SITE).id
        self._gripper_body = m.body(block_model.GRIPPER_BODY).id
        self._mocap = int(m.body_mocapid[m.body(block_model.MOCAP_BODY).id])
        d = self.data   # views into mjData (its arrays never move), read and written every step
        self._grip_xpos = d.site_xpos[self._grip_site]
        self._object_xpos = d.xpos[m.site_bodyid[self._object_site]]
        self._gripper_xpos, self._gripper_xquat = d.xpos[self._gripper_body], d.xquat[self._gripper_body]
        self._mocap_pos, self._mocap_quat = d.mocap_pos[self._mocap], d.mocap_quat[self._mocap]
        self._kick_qvel = self._object_dof + KICK_AXES[self.kick_axis]

    def _controller_config(self):
        m = self.model
        joints = [m.joint(n) for n in block_model.FINGER_JOINTS]
        actuators = [m.actuator(n) for n in block_model.FINGER_ACTUATORS]
        config = _core.ControllerConfig.joint_space(
            series_stiffness=[float(a.gainprm[0]) for a in actuators],
            joint_lower=[float(j.range[0]) for j in joints],
            joint_upper=[float(j.range[1]) for j in joints],
            actuator_lower=[float(a.ctrlrange[0]) for a in actuators],
            actuator_upper=[float(a.ctrlrange[1]) for a in actuators],
            k_max=K_MAX, k_lim_min=K_LIM_MIN, dt=float(m.opt.timestep), force_filter_tau=0.05)
        config.force_estimate = self.force_estimate
        return config

    def _settle(self) -> None:
        """Fetch's set-up: arm joints at their initial values, the gripper 0.2 m above its working
        height pointing down, 10 policy steps to settle; remembers that state for every reset."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for name, value in (("robot0:slide0", 0.405), ("robot0:slide1", 0.48), ("robot0:slide2", 0.0)):
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
        d.qpos[self._object_qpos:self._object_qpos + 7] = [1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0]
        mujoco.mj_forward(m, d)
        d.mocap_pos[self._mocap] = d.site_xpos[self._grip_site] + np.array([-0.498, 0.005, -0.431 + 0.2])
        d.mocap_quat[self._mocap] = GRIPPER_QUAT
        self._reset_controller()
        for _ in range(10):
            self.simulation.step(self._finger_q(), K_MAX, K_MAX, PHYSICS_STEPS)
        self.initial_grip = d.site_xpos[self._grip_site].copy()
        self.table_height = float(d.site_xpos[self._object_site][2])
        self._initial_state = self._physics_state()

    def _finger_q(self) -> np.ndarray:
        return self.data.qpos[self._finger_qpos].copy()

    # ------------------------------------------------------------------------------ task hooks
    def _reset_episode(self, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._restore_physics_state(self._initial_state)
        grip_xy = self.initial_grip[:2]
        object_xy = grip_xy.copy()
        while np.linalg.norm(object_xy - grip_xy) < OBJECT_MIN_DISTANCE:
            object_xy = grip_xy + rng.uniform(-GOAL_RANGE, GOAL_RANGE, size=2)
        self.data.qpos[self._object_qpos:self._object_qpos + 2] = object_xy
        self.goal = np.concatenate([grip_xy + rng.uniform(-GOAL_RANGE, GOAL_RANGE, size=2),
                                    [self.table_height + rng.uniform(0.0, GOAL_HEIGHT)]])
        self.model.site_pos[self._target_site] = self.goal - self.data.xpos[
            self.model.site_bodyid[self._target_site]]
        mujoco.mj_forward(self.model, self.data)
        self._reset_controller()
        self.controller.set_setpoint(self._finger_q(), K_MAX, K_MAX)
        self._last_applied = (0.0, K_MAX, K_MAX)
        return self._observe(rng.uniform(-1.0, 1.0, size=3), control_failure=False)

    def _step_episode(self, a: np.ndarray, u: list[float], failed: bool
                      ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        k, k_lim = self._stiffness_action(a)
        # control failure: the finger part repeats; the arm motion and the stiffness integrators go on
        g, k, k_lim = self._repeat_if_failed(failed, (float(a[3]), k, k_lim))
        self._move_arm(a[:3])
        x_d = np.minimum(np.maximum(self._finger_q() + g, -1.0), 1.0)
        self.simulation.step(x_d, k, k_lim, PHYSICS_STEPS)
        noise = [2.0 * u[1] - 1.0, 2.0 * u[2] - 1.0, 2.0 * u[3] - 1.0]
        obs, info = self._observe(noise, control_failure=failed)
        if self.uncertainties.velocity_perturbation and info["object_grip_distance"] < KICK_DISTANCE:
            # takes effect in the next step, like the authors' kick applied while observing
            self.data.qvel[self._kick_qvel] += KICK_SPEED * (2.0 * u[4] - 1.0)
        return obs, self._step_reward(obs, info), False, False, info

    def _reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                force_est: np.ndarray) -> np.ndarray:
        return block_reward(achieved_goal, desired_goal, force_est, self.distance_threshold,
                            self.force_weight)

    def _goal_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return authors_block_reward(achieved_goal, desired_goal, self.distance_threshold)

    # ---------------------------------------------------------------------------- internals
    def _move_arm(self, delta: np.ndarray) -> None:
        """The mocap target re-centred on the gripper, moved by 0.05 m per unit action, pointing
        down (Fetch's mocap control)."""
        self._mocap_pos[:] = self._gripper_xpos + MOCAP_STEP * delta
        quat = self._gripper_xquat + _QUAT_OFFSET
        self._mocap_quat[:] = quat / math.sqrt(quat.dot(quat))   # np.linalg.norm's arithmetic

    def _observe(self, noise: list[float], control_failure: bool
                 ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        grip = self._grip_xpos.copy()
        object_true = self._object_xpos.copy()
        observed = object_true + (POSITION_NOISE * np.array(noise) if self.uncertainties.observation_noise
                                  else 0.0)
        force = self.controller.force_estimate   # [F_l, F_r] N, a new array
        controller, simulation = self.controller, self.simulation
        k, k_lim = controller.k, controller.k_lim
        goal_error, to_grip = self.goal - observed, observed - grip
        n_obs = len(self.observation_labels)
        vector = np.empty(n_obs)
        vector[0:3], vector[3:6], vector[6:8] = grip, to_grip, self._finger_q()
        vector[8:11], vector[11:13] = goal_error, force / FORCE_SCALE
        if self.stiffness:
            vector[13], vector[14] = k / self.k_max, k_lim / self.k_max
        achieved, desired = observed, self.goal.copy()
        if self.goal_includes_force:
            achieved = np.concatenate([observed, force / FORCE_SCALE])
            desired = np.concatenate([desired, [0.0, 0.0]])
        obs = {"observation": vector, "achieved_goal": achieved, "desired_goal": desired}
        squeeze = -float(force.sum())
        force_true = simulation.force_true
        info = {
            "is_success": math.sqrt(goal_error.dot(goal_error)) < self.distance_threshold,
            "is_safe": squeeze < self.fragility_threshold,
            "force_est": force,
            "squeeze_force_est": squeeze,
            "force_true": force_true,
            "force_true_peak": max(simulation.force_true_peak, force_true),
            "object_grip_distance": math.sqrt(to_grip.dot(to_grip)),
            "object_position": object_true,
            "k": k, "k_lim": k_lim, "k_max": self.k_max,
            "control_failure": bool(control_failure),
        }
        return obs, info
