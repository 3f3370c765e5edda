"""``scape/Chip-v0``: a hand on a compliant wrist slides a fragile chip up a 45-degree incline.

The model is gymnasium-robotics' Shadow hand changed into the authors' Chip hand, with the
scene and the chip (``scape.tasks.chip.model``). Per policy step
(dt = 0.04 s) Python moves the two wrist slides' targets (WRJ2 down the incline, WRJ1 along x) and
sets the wrist hinge's set-point; the C++ loop (``scape._core.MujocoSimulation``) then runs the C++
``StiffnessController`` and ``mj_step`` 20 times (500 Hz), the GIL released. The controller's task
map for Chip is the wrist hinge WRJ0 (``ControllerConfig.joint_space``, the grasp entry), so the
stiffness law, its limits, the force estimate and its 0.05 s filter are those of every task.

docs/chip_env.md holds the observation table, the reward, the uncertainties and the deviations.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from scape import _core
from scape.tasks.chip import model as chip_model
from scape.tasks.scene_view import FreeCamera, SceneView
from scape.tasks.task_env import (FORCE_ESTIMATES, TaskEnv, require_choice, require_non_negative,
                                  require_positive)
from scape.tasks.uncertainties import Uncertainties

ENV_ID = "scape/Chip-v0"
ENV_VERSION = 2   # 1: the hand and chip from the Shadow hand and the authors' numbers;
                  # 2: the goal's velocity entries in m per step, as the authors' code
CAMERA = FreeCamera(lookat=(1.0, 0.92, 0.08), distance=1.25, azimuth=140.0, elevation=-25.0)

K_MAX = 50.0                     # N m/rad: the wrist servo's kp, the passive stiffness
K_LIM_MIN = K_MAX / 25.0         # the paper's lower bound of k_lim; the authors' code: 10
AUTHORS_K_LIM_MIN = 10.0
FORCE_SCALE = 2.0 * K_MAX        # observation: F / (2 k_max), the authors' F / 100
SLIDE_STEP = 0.05                # m of slide target per unit action
SLIDE_LIMIT = 0.5                # m, the slides' ctrlrange: targets are kept inside it
PHYSICS_STEPS = 20               # per policy step: 20 x 0.002 s = 0.04 s
POSITION_NOISE = 0.01            # m, U(-1, 1) cm on each coordinate of the observed chip
KICK_SPEED = 0.5                 # m/s, U(-0.5, 0.5) added to the chip's velocity along x1
KICK_DISTANCE = 0.03             # m: kicked while the (observed) chip is this close to the grip
GOAL_VELOCITY_WEIGHT = 5.0       # achieved goal = [chip, 5 x fingertip velocity x dt] (m per
                                 # step, the authors' grip_velp * 5.0 with grip_velp = xvelp * dt)
CHIP_X_RANGE = 0.25              # m: chip x + U(-0.25, 0.25)
GOAL_BASE = (1.015, 0.78, -0.09)   # m: goal = base + (U(-0.24, 0.21), u, u), u ~ U(0, 0.3)
GOAL_X = (GOAL_BASE[0] - 0.24, GOAL_BASE[0] + 0.21)   # m, goal x range
GOAL_UP_SLOPE = 0.30             # m: u, up the incline's (y, z) diagonal
FRAGILITY_THRESHOLD = 200.0      # N of filtered touch force: the chip breaks above it
TRUE_FORCE_TAU = 0.1             # s, the touch sensor's filter (authors' code)
SETTLE_STEPS = 10

OBSERVATION_LABELS: tuple[str, ...] = (
    "grip_x", "grip_y", "grip_z", "chip-grip_x", "chip-grip_y", "chip-grip_z", "q_WRJ0",
    "goal-chip_x", "goal-chip_y", "goal-chip_z", "grip_vx*dt", "grip_vy*dt", "grip_vz*dt",
    "F/(2k_max)", "k/k_max", "k_lim/k_max",
)
GOAL_LABELS = ("x", "y", "z", "5vx*dt", "5vy*dt", "5vz*dt")


def authors_chip_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray,
                        distance_threshold: float) -> np.ndarray:
    """The authors' reward with the wrist force inside the goal (their fetch_env.py, Chip): the
    distance over the chip position and 5 x fingertip velocity x dt, and pressing beyond the goal's
    force entry (zero, relabelled by HER like the rest) costs 2 per unit of F / (2 k_max)."""
    ag, g = np.asarray(achieved_goal), np.asarray(desired_goal)
    distance = np.linalg.norm(ag[..., :6] - g[..., :6], axis=-1)
    fragile = np.maximum(ag[..., 6] - g[..., 6], 0.0)
    return -(distance >= distance_threshold).astype(np.float64) - 2.0 * fragile


def chip_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray, force_est: np.ndarray,
                distance_threshold: float, force_weight: float) -> np.ndarray:
    """R = r_task + r_safety (paper A.2), vectorised: r_task = 0 where the 6-D goal (chip position
    and 5 x fingertip velocity x dt) is within ``distance_threshold``, else -1; r_safety =
    -force_weight |F_est| (N m, the wrist torque estimate)."""
    distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
    r_task = -(distance >= distance_threshold).astype(np.float64)
    return r_task - force_weight * np.linalg.norm(force_est, axis=-1)


class ChipEnv(TaskEnv):
    """Goal-conditioned fragile chip sliding with a compliant wrist.

    Args:
        control: ``"stiffness"`` (action ``[a0, a1, a2, a_k, a_klim]``) or ``"position"``
            (``[a0, a1, a2]``, k = k_lim = k_max).
        uncertainties: True/False for all, or a mapping / ``Uncertainties`` per kind (paper A.3:
            chip position noise, velocity kick along x1 near the fingertip, control failure).
            ``velocity_perturbation=False`` is the authors' code (no kick on Chip).
        distance_threshold: goal distance d (m), paper 5 cm.
        force_weight: alpha of r_safety (per N m), paper 2e-2.
        fragility_threshold: the chip breaks when the filtered touch force exceeds this (N, 200).
        k_lim_min: lower bound of k_lim (N m/rad): the paper's k_max/25 (default) or the authors' 10.
        goal_includes_force: False (paper): the penalty reads the wrist force estimate from
            ``info``. True (the authors' code): achieved goal = [chip, 5 x fingertip velocity x dt,
            F / (2 k_max)], desired goal = [goal, 0, 0, 0, 0], reward ``authors_chip_reward``,
            all of it relabelled by HER.
        force_estimate: ``"deflection"`` or ``"commanded"`` (``ControllerConfig.force_estimate``;
            the authors' code reads the commanded wrist torque, 50 (ctrl - q)).
        render_mode: None or ``"rgb_array"``.
    """

    env_version = ENV_VERSION   # written into demonstration files; checked when they load

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    reward_info_shapes = {"force_est": (1,)}
    step_draws = 5     # [control failure, noise x, y, z, kick]
    action_names = ("a0", "a1", "a2", "a_k", "a_klim")

    def __init__(self, control: str = "stiffness",
                 uncertainties: bool | Mapping[str, bool] | Uncertainties = True,
                 distance_threshold: float = 0.05, force_weight: float = 2e-2,
                 fragility_threshold: float = FRAGILITY_THRESHOLD, k_lim_min: float = K_LIM_MIN,
                 goal_includes_force: bool = False, force_estimate: str = "deflection",
                 render_mode: str | None = None, render_size: tuple[int, int] = (480, 640)) -> None:
        super().__init__()
        self._init_task(control, uncertainties, render_mode)
        if not (math.isfinite(k_lim_min) and 0 < k_lim_min <= K_MAX):
            raise ValueError(f"k_lim_min must be in (0, {K_MAX:g}], got {k_lim_min!r}")
        self.distance_threshold = require_positive("distance_threshold", distance_threshold)
        self.fragility_threshold = require_positive("fragility_threshold", fragility_threshold)
        self.force_weight = require_non_negative("force_weight", force_weight)
        self.goal_includes_force = bool(goal_includes_force)
        self.force_estimate = require_choice("force_estimate", force_estimate, FORCE_ESTIMATES)

        self.model = chip_model.build_chip_model()
        self._view = SceneView(self.model, render_size, CAMERA)
        self.data = mujoco.MjData(self.model)
        self.dt = PHYSICS_STEPS * float(self.model.opt.timestep)
        self._ids()
        self.controller = _core.StiffnessController(self._controller_config(float(k_lim_min)))
        self.k_max = float(self.controller.k_max)
        self._init_stiffness_command()
        self.simulation = _core.MujocoSimulation(
            self.model, self.data, self.controller, joint_names=[chip_model.WRIST_HINGE],
            actuator_names=[chip_model.HINGE_ACTUATOR], actuator_scale=1.0,
            physics_steps_per_cycle=1, force_sensor=chip_model.TOUCH_SENSOR,
            force_filter_tau=TRUE_FORCE_TAU, kinematics_after_step=True)
        self._settle()

        n_action = 5 if self.stiffness else 3
        self.action_labels = self.action_names[:n_action]
        self.observation_labels = OBSERVATION_LABELS if self.stiffness else OBSERVATION_LABELS[:14]
        self.goal_labels = GOAL_LABELS + (("F/(2k_max)",) if self.goal_includes_force else ())
        self._init_spaces(len(self.observation_labels), len(self.goal_labels), n_action)
        self.goal = np.zeros(3)
        self._slide_targets = [0.0, 0.0]
        self._last_applied = (0.0, K_MAX, K_MAX)   # the wrist part (a2, k, k_lim) last applied

    # ----------------------------------------------------------------------------------- set-up
    def _ids(self) -> None:
        m = self.model
        self._chip_qpos = int(m.jnt_qposadr[m.joint(chip_model.OBJECT_JOINT).id])
        self._chip_dof = int(m.jnt_dofadr[m.joint(chip_model.OBJECT_JOINT).id])
        self._chip_body = m.body(chip_model.OBJECT_BODY).id
        self._hinge_qpos = int(m.jnt_qposadr[m.joint(chip_model.WRIST_HINGE).id])
        self._slide_ctrl = [m.actuator(n).id for n in chip_model.SLIDE_ACTUATORS]
        self._grip_site = m.site(chip_model.GRIP_SITE).id
        self._target_body = m.body(chip_model.TARGET_BODY).id
        # x1 of the paper: the first forearm actuator's direction, WRJ2 (down the incline)
        self._kick_direction = -chip_model.UP_SLOPE
        # views into mjData (valid while self.data lives) and buffers of the step path
        d = self.data
        self._ctrl, self._qpos = d.ctrl, d.qpos
        self._grip_xpos = d.site_xpos[self._grip_site]
        self._chip_xpos = d.xpos[self._chip_body]
        self._chip_linear_velocity = d.qvel[self._chip_dof:self._chip_dof + 3]
        self._grip_twist = np.empty(6)
        self._part_geoms = [m.geom(name).id for name in chip_model.PART_GEOMS]
        self._part_materials = [m.material(name).id for name in chip_model.PART_MATERIALS]
        self._hinge_setpoint = np.zeros(1)

    def _controller_config(self, k_lim_min: float):
        m = self.model
        joint, actuator = m.joint(chip_model.WRIST_HINGE), m.actuator(chip_model.HINGE_ACTUATOR)
        config = _core.ControllerConfig.joint_space(
            series_stiffness=[float(actuator.gainprm[0])],
            joint_lower=[float(joint.range[0])], joint_upper=[float(joint.range[1])],
            actuator_lower=[float(actuator.ctrlrange[0])],
            actuator_upper=[float(actuator.ctrlrange[1])],
            k_max=K_MAX, k_lim_min=k_lim_min, dt=float(m.opt.timestep), force_filter_tau=0.05)
        config.force_estimate = self.force_estimate
        return config

    def _settle(self) -> None:
        """The chip settles against the lip for 10 policy steps, targets at zero; that state is
        restored at every reset."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self._reset_controller()
        self.data.ctrl[:] = 0.0
        for _ in range(SETTLE_STEPS):
            self.simulation.step(np.zeros(1), K_MAX, K_MAX, PHYSICS_STEPS)
        self.initial_chip = self.data.xpos[self._chip_body].copy()
        self._initial_state = self._physics_state()

    def _hinge_q(self) -> float:
        return float(self._qpos[self._hinge_qpos])

    # ------------------------------------------------------------------------------ task hooks
    def _reset_episode(self, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._restore_physics_state(self._initial_state)
        self.data.qpos[self._chip_qpos] += rng.uniform(-CHIP_X_RANGE, CHIP_X_RANGE)
        up = rng.uniform(0.0, GOAL_UP_SLOPE)
        self.goal = np.array([rng.uniform(*GOAL_X), GOAL_BASE[1] + up, GOAL_BASE[2] + up])
        self.model.body_pos[self._target_body] = self.goal
        self.data.ctrl[:] = 0.0
        self._slide_targets = [0.0, 0.0]
        mujoco.mj_forward(self.model, self.data)
        self._reset_controller()
        self.controller.set_setpoint(np.array([self._hinge_q()]), K_MAX, K_MAX)
        self._last_applied = (0.0, K_MAX, K_MAX)
        return self._observe(rng.uniform(-1.0, 1.0, size=3), control_failure=False)

    def _step_episode(self, action: np.ndarray, u: list[float], failed: bool
                      ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = action.tolist()
        k, k_lim = self._stiffness_action(a)
        # control failure: the wrist part repeats; the slides and the stiffness integrators go on
        a2, k, k_lim = self._repeat_if_failed(failed, (a[2], k, k_lim))
        targets, ctrl = self._slide_targets, self._ctrl
        for i in (0, 1):
            targets[i] = min(max(targets[i] + SLIDE_STEP * a[i], -SLIDE_LIMIT), SLIDE_LIMIT)
            ctrl[self._slide_ctrl[i]] = targets[i]
        self._hinge_setpoint[0] = min(max(self._hinge_q() + a2, -1.0), 1.0)
        self.simulation.step(self._hinge_setpoint, k, k_lim, PHYSICS_STEPS)
        obs, info = self._observe((2.0 * u[1] - 1.0, 2.0 * u[2] - 1.0, 2.0 * u[3] - 1.0),
                                  control_failure=failed)
        if self.uncertainties.velocity_perturbation and info["chip_grip_distance"] < KICK_DISTANCE:
            # takes effect in the next step, as Block's kick
            self._chip_linear_velocity += (KICK_SPEED * (2.0 * u[4] - 1.0)) * self._kick_direction
        return obs, self._step_reward(obs, info), False, False, info

    def _reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                force_est: np.ndarray) -> np.ndarray:
        return chip_reward(achieved_goal, desired_goal, force_est, self.distance_threshold,
                           self.force_weight)

    def _goal_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return authors_chip_reward(achieved_goal, desired_goal, self.distance_threshold)

    def render(self) -> np.ndarray | None:
        """The scene, the chip drawn red once it has been crushed in this episode (the filtered
        touch force above the fragility threshold at some step), as the authors' env shows it."""
        broken = self.simulation.force_true_peak > self.fragility_threshold
        self.model.geom_matid[self._part_geoms] = self._part_materials[int(broken)]
        return super().render()

    # ---------------------------------------------------------------------------- internals
    def _step_reward(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> float:
        """``chip_reward`` of one step, in scalar arithmetic (cheaper than numpy at this size)."""
        if self.goal_includes_force:
            return super()._step_reward(obs, info)
        achieved, desired = obs["achieved_goal"].tolist(), obs["desired_goal"].tolist()
        distance = math.sqrt(sum((x - y) * (x - y) for x, y in zip(achieved, desired)))
        r_task = -1.0 if distance >= self.distance_threshold else 0.0
        return r_task - self.force_weight * abs(float(info["force_est"][0]))

    def _observe(self, noise: tuple[float, float, float], control_failure: bool
                 ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        # three-vectors as Python floats: cheaper than numpy at this size, the same arithmetic
        grip, goal = self._grip_xpos.tolist(), self.goal.tolist()
        chip_true = self._chip_xpos.copy()
        observed = chip_true.tolist()
        if self.uncertainties.observation_noise:
            observed = [x + POSITION_NOISE * n for x, n in zip(observed, noise)]
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._grip_site,
                                 self._grip_twist, 0)
        velocity = self._grip_twist[3:].tolist()   # linear, world frame
        force = self.controller.force_estimate   # [F] N m, a new array
        k, k_lim = self.controller.k, self.controller.k_lim
        to_grip = [x - y for x, y in zip(observed, grip)]
        to_goal = [x - y for x, y in zip(goal, observed)]
        per_step = [v * self.dt for v in velocity]   # m per policy step
        values = (grip + to_grip + [self._hinge_q()] + to_goal + per_step
                  + [float(force[0]) / FORCE_SCALE])
        if self.stiffness:
            values += [k / self.k_max, k_lim / self.k_max]
        achieved = observed + [GOAL_VELOCITY_WEIGHT * v for v in per_step]
        desired = goal + [0.0, 0.0, 0.0]
        if self.goal_includes_force:
            achieved, desired = achieved + [float(force[0]) / FORCE_SCALE], desired + [0.0]
        obs = {"observation": np.array(values), "achieved_goal": np.array(achieved),
               "desired_goal": np.array(desired)}
        force_true = self.simulation.force_true
        info = {
            "is_success": _norm3(to_goal) < self.distance_threshold,
            "is_safe": force_true < self.fragility_threshold,
            "force_est": force,
            "force_true": force_true,
            "force_true_peak": max(self.simulation.force_true_peak, force_true),
            "chip_grip_distance": _norm3(to_grip),
            "object_position": chip_true,
            "k": k, "k_lim": k_lim, "k_max": self.k_max,
            "control_failure": control_failure,
        }
        return obs, info


def _norm3(v: list[float]) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
