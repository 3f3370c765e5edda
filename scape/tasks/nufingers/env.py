"""``scape/NuFingers-v0``: two tendon-driven fingers rotate a sprung object to a goal angle.

The MuJoCo model (``sim/nufingers/nufingers.xml``) is stepped by the C++ control loop
(``scape._core.NuFingersSimulation``): per policy step (``dt`` = 0.2 s) it runs the C++
``StiffnessController`` and ``mj_step`` at every physics step (0.002 s, 500 Hz like the robot's
loop), the GIL released. Python only turns the policy action into a set-point (the C++ ``ActionLaw``),
draws the uncertainties and builds the observation (``scape.tasks.nufingers.observation``).

See docs/nufingers_env.md for the model, the observation table, the reward and every deviation from
the paper and from the authors' code.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np

from scape import _core
from scape.tasks.nufingers.observation import (
    POSITION_LABELS,
    STIFFNESS_LABELS,
    NuFingersObserver,
    observation_size,
)
from scape.tasks.nufingers.randomisation import (
    DEFAULT_RANGES,
    ObjectModelEditor,
    ObjectParameters,
    RandomisationRanges,
    sample_parameters,
)
from scape.paths import sim_dir
from scape.tasks.nufingers.robot import controller_config, load_nufingers
from scape.tasks.scene_view import SceneView
from scape.tasks.task_env import TaskEnv, require_non_negative, require_positive
from scape.tasks.uncertainties import Uncertainties

ENV_ID = "scape/NuFingers-v0"
ENV_VERSION = 0

JOINT_NAMES = ("left_joint1", "left_joint2", "right_joint1", "right_joint2")
ACTUATOR_NAMES = ("T1_L", "T2_L", "T1_R", "T2_R")
OBJECT_JOINT = "object_hinge"
TOUCH_SENSOR = "object_touch"

# Uncertainties (paper A.3).
ANGLE_NOISE = 0.02  # rad, U(-0.02, 0.02) on the observed object angle, every step
VELOCITY_KICK = 0.5  # rad/s, U(-0.5, 0.5) added to the object's angular velocity, every grasped step
TRANSMISSIONS = ("series_spring", "stiff_servo")
# "stiff_servo": the tendon is driven by the motor's position loop directly. The authors' simulation
# uses kp 100 at gear 1/Rm (the authors' Nufingers_scape.xml), the gains of the NuFingers motors' MIT loop
# (hardware/nufingers/motors.yaml): kp / Rm^2, about 1.23e5 N/m of tendon.
SERVO_KP = 100.0  # N m/rad
SERVO_KD = 1.0    # N m s/rad
GRASP_FORCE = 0.1  # N: "grasped" = filtered ground-truth force above this

# Goal: phi_goal = +-(7 pi/32 + U(-pi/32, pi/32)), sign equiprobable.
GOAL_CENTRE = 7.0 * math.pi / 32.0
GOAL_SPREAD = math.pi / 32.0
# The goals the env draws (and policies are trained on): GOAL_MIN <= |phi_goal| <= GOAL_MAX (rad).
GOAL_MIN = GOAL_CENTRE - GOAL_SPREAD  # 3 pi/16 = 0.589
GOAL_MAX = GOAL_CENTRE + GOAL_SPREAD  # pi/4 = 0.785


def check_goal(goal: float) -> float:
    """``goal`` as a float if it is a goal of this env (finite, GOAL_MIN <= |goal| <= GOAL_MAX, either
    sign); else ValueError with a one-line message that gives the range."""
    try:
        value = float(goal)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and GOAL_MIN - 1e-12 <= abs(value) <= GOAL_MAX + 1e-12):
        raise ValueError(f"goal {goal!r} rad is not a NuFingers goal: it must be finite with "
                         f"{GOAL_MIN:.4f} <= |goal| <= {GOAL_MAX:.4f} rad (3pi/16 to pi/4, either sign: "
                         "the goals the env draws and policies are trained on)")
    return value


def nufingers_reward(
    achieved_goal: np.ndarray,
    desired_goal: np.ndarray,
    force_est: np.ndarray,
    joint_motion: np.ndarray,
    success_threshold: float,
    force_weight: float,
    motion_weight: float,
) -> np.ndarray:
    """R = r_task + r_safety, vectorised over leading dimensions.

    r_task = 0 where |phi - phi_goal| < success_threshold, else -1;
    r_safety = -force_weight ||F_est|| - motion_weight ||dq|| (F_est (..., 2) in N, dq (..., 4) in
    rad per policy step).
    """
    error = np.abs(np.asarray(achieved_goal)[..., 0] - np.asarray(desired_goal)[..., 0])
    r_task = -(error >= success_threshold).astype(np.float64)
    r_safety = -force_weight * np.linalg.norm(force_est, axis=-1) - motion_weight * np.linalg.norm(
        joint_motion, axis=-1
    )
    return r_task + r_safety


def goal_nufingers_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray,
                          success_threshold: float, force_weight: float,
                          motion_weight: float) -> np.ndarray:
    """:func:`nufingers_reward` with the force and the motion inside the goal
    (``goal_includes_force``): goal = [phi, F_l, F_r, dq (4)], desired [phi_goal, 0, ..., 0];
    the safety term is the distance of the achieved force and motion from the desired ones, so
    with the desired zeros it is the env's own reward, and HER may relabel every entry."""
    ag, g = np.asarray(achieved_goal), np.asarray(desired_goal)
    r_task = -(np.abs(ag[..., 0] - g[..., 0]) >= success_threshold).astype(np.float64)
    return (r_task - force_weight * np.linalg.norm(ag[..., 1:3] - g[..., 1:3], axis=-1)
            - motion_weight * np.linalg.norm(ag[..., 3:7] - g[..., 3:7], axis=-1))


class NuFingersEnv(TaskEnv):
    """Goal-conditioned NuFingers object rotation, stiffness or position control.

    Args:
        control: ``"stiffness"`` (action ``[a_l, a_theta, a_k, a_klim]``) or ``"position"``
            (``[a_l, a_theta]``, k = k_lim = k_max).
        uncertainties: True/False for all, or a mapping / :class:`Uncertainties` per kind.
        domain_randomisation: randomise the object at reset (else the middle of every range).
        randomisation_ranges: :class:`RandomisationRanges` (default: DEFAULT_RANGES).
        success_threshold: d in |phi - phi_goal| < d (rad); paper pi/16, authors pi/32.
        force_weight, motion_weight: alpha (per N) and beta (per rad/step) of r_safety.
        fragility_threshold: ground-truth force (N, filtered) at or above which the object breaks.
        transmission: ``"series_spring"`` (the robot: each motor drives its tendon through a
            1400 N/m spring, nufingers.yaml) or ``"stiff_servo"`` (a rigid tendon driven by the
            motor's own position loop, kp 100 N m/rad and kd 1 N m s/rad, as in the authors'
            simulation; the controller is given that stiffness, so its force estimate stays
            right). docs/nufingers_env.md compares them.
        physics_timestep: MuJoCo timestep (s); physics_steps_per_control: physics steps per
            controller cycle; policy_dt: seconds per env step. Defaults 0.002 / 1 / 0.2 (controller
            at 500 Hz, 100 cycles per step); the authors' setting is 0.01 / 1 / 0.2 (20 steps).
        goal_includes_force: False (paper): the goal is the object angle and the penalty reads
            the force estimate and the joint motion from ``info``. True (the layout of Block's
            and Chip's option of that name): achieved goal = [phi, F_l, F_r, dq], desired goal =
            [phi_goal, 0, ..., 0], the same reward computed from the goals alone, so that a
            replay buffer that stores no info (Stable-Baselines3's ``HerReplayBuffer`` with its
            defaults) trains the env.
        render_mode: None or ``"rgb_array"``.
    """

    env_version = ENV_VERSION   # written into demonstration files; checked when they load

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}
    # The per-step info entries compute_reward reads (stored with every transition and demo).
    reward_info_shapes = {"force_est": (2,), "joint_motion": (4,)}
    step_draws = 3     # [control failure, angle noise, velocity kick]
    goal_labels = ("phi",)

    def __init__(
        self,
        control: str = "stiffness",
        uncertainties: bool | Mapping[str, bool] | Uncertainties = True,
        domain_randomisation: bool = True,
        randomisation_ranges: RandomisationRanges = DEFAULT_RANGES,
        success_threshold: float = math.pi / 16.0,
        force_weight: float = 0.4,
        motion_weight: float = 1.0,
        fragility_threshold: float = 4.5,
        transmission: str = "series_spring",
        physics_timestep: float = 0.002,
        physics_steps_per_control: int = 1,
        policy_dt: float = 0.2,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
        goal_includes_force: bool = False,
    ) -> None:
        super().__init__()
        self._init_task(control, uncertainties, render_mode)
        self.goal_includes_force = bool(goal_includes_force)
        if self.goal_includes_force:
            self.goal_labels = ("phi", "F_l", "F_r", "dq_L1", "dq_L2", "dq_R1", "dq_R2")
        self.domain_randomisation = bool(domain_randomisation)
        self.randomisation_ranges = randomisation_ranges
        self.success_threshold = require_positive("success_threshold", success_threshold)
        self.fragility_threshold = require_positive("fragility_threshold", fragility_threshold)
        self.force_weight = require_non_negative("force_weight", force_weight)
        self.motion_weight = require_non_negative("motion_weight", motion_weight)

        self.model = mujoco.MjModel.from_xml_path(str(sim_dir() / "nufingers.xml"))
        self._view = SceneView(self.model, render_size, "top")
        self.model.opt.timestep = float(physics_timestep)
        self.data = mujoco.MjData(self.model)
        self._qpos, self._qvel = self.data.qpos, self.data.qvel   # mjData's arrays never move
        control_period = physics_timestep * physics_steps_per_control
        cycles = policy_dt / control_period
        self.n_control_cycles = int(round(cycles))
        if self.n_control_cycles < 1 or abs(cycles - self.n_control_cycles) > 1e-9:
            raise ValueError(
                f"policy_dt ({policy_dt}) must be a whole number of control periods ({control_period})"
            )
        self.dt = self.n_control_cycles * control_period

        self._editor = ObjectModelEditor(self.model)
        self._object_qpos = self.model.jnt_qposadr[self.model.joint(OBJECT_JOINT).id]
        self._object_dof = self.model.jnt_dofadr[self.model.joint(OBJECT_JOINT).id]
        self._finger_qpos = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        first = int(self._finger_qpos[0])
        if np.array_equal(self._finger_qpos, np.arange(first, first + 4)):
            self._finger_qpos = slice(first, first + 4)  # contiguous: a view, no fancy indexing
        self._actuators = np.array([self.model.actuator(n).id for n in ACTUATOR_NAMES])
        self.robot = load_nufingers()
        if transmission not in TRANSMISSIONS:
            raise ValueError(f"transmission must be one of {', '.join(TRANSMISSIONS)}, got "
                             f"{transmission!r}")
        self.transmission = transmission
        if transmission == "stiff_servo":
            rm2 = float(self.robot.motor_pulley_radius) ** 2
            self.robot = replace(self.robot, tendon_stiffness=np.full(4, SERVO_KP / rm2))
        self._set_transmission(self.robot.tendon_stiffness,
                               SERVO_KD if transmission == "stiff_servo" else 0.0)
        self.motor_pulley_radius = float(self.robot.motor_pulley_radius)
        self.controller_config = controller_config(self.robot, dt=control_period)
        self.controller = _core.StiffnessController(self.controller_config)
        self.k_max = float(self.controller_config.k_max)
        self.action_law = _core.ActionLaw(self.k_max)
        self.simulation = _core.NuFingersSimulation(
            self.model,
            self.data,
            self.controller,
            joint_names=list(JOINT_NAMES),
            actuator_names=list(ACTUATOR_NAMES),
            motor_pulley_radius=self.motor_pulley_radius,
            physics_steps_per_cycle=int(physics_steps_per_control),
            force_sensor=TOUCH_SENSOR,
            force_filter_tau=float(self.controller_config.force_filter_tau),
        )
        self.kinematics = _core.FingerKinematics(str(self.controller_config.urdf_path))
        self.object_centre = np.asarray(self.controller_config.object_centre, dtype=np.float64)
        self.observer = NuFingersObserver(
            self.kinematics,
            self.object_centre,
            np.asarray(self.controller_config.grasp_axes, dtype=np.float64),
            self.k_max,
            self.stiffness,
        )
        self._routing = np.asarray(self.controller_config.routing, dtype=np.float64)
        self.home_q = self._home_posture()

        n_action = 4 if self.stiffness else 2
        self.action_labels = ("a_l", "a_theta", "a_k", "a_klim")[:n_action]
        self.observation_labels = STIFFNESS_LABELS if self.stiffness else POSITION_LABELS
        self._init_spaces(observation_size(self.stiffness), len(self.goal_labels), n_action)

        self.goal = 0.0
        self.object_parameters: ObjectParameters = self._editor.read()
        self._last_applied = np.zeros(n_action)

    # ----------------------------------------------------------------------------------- set-up
    def _set_transmission(self, tendon_stiffness: np.ndarray, motor_damping: float) -> None:
        """The position actuators are the transmission: tendon force K_T (ctrl Rm - length) with
        gear 1/Rm means kp = K_T Rm^2 (the robot description is the one source of K_T); kv is the
        motor loop's damping in N m s/rad. A damped stiff servo needs the implicit integrator: at
        2 ms explicit Euler diverges with 1.2e5 N/m on these light links."""
        rm = float(self.robot.motor_pulley_radius)
        for name, k_t in zip(ACTUATOR_NAMES, tendon_stiffness):
            actuator = self.model.actuator(name)
            actuator.gainprm[0] = k_t * rm * rm
            actuator.biasprm[1] = -k_t * rm * rm
            actuator.biasprm[2] = -motor_damping
        if motor_damping > 0.0:
            self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    def _home_posture(self) -> np.ndarray:
        """Joint angles that put both tips at the action law's initial set-point (l = L0/2, theta = 0),
        so that an episode starts in equilibrium, with no contact and zero spring force."""
        self.action_law.reset()
        target = np.asarray(self.action_law.setpoint, dtype=np.float64)
        q = np.array(self.robot.initial_q, dtype=np.float64)  # the authors' initial pose
        for _ in range(50):
            x = self.observer.task_position(q)
            error = target - x
            error[1::2] = (error[1::2] + np.pi) % (2 * np.pi) - np.pi
            if np.max(np.abs(error)) < 1e-13:
                break
            tips = self.kinematics.tip_positions(q)
            jac = self.kinematics.tip_jacobians(q)  # (2, 3, 4)
            for f in range(2):
                d = tips[f, :2] - self.object_centre
                l2 = float(d @ d)
                polar = np.array([[d[0], d[1]], [-d[1], d[0]]]) / np.array([[np.sqrt(l2)], [l2]])
                cols = slice(2 * f, 2 * f + 2)
                j = polar @ jac[f, :2, cols]
                q[cols] += np.linalg.solve(j, error[2 * f : 2 * f + 2])
        else:
            raise RuntimeError("could not find the home posture of the fingers")
        lower = np.asarray(self.controller_config.joint_lower)
        upper = np.asarray(self.controller_config.joint_upper)
        if np.any(q < lower) or np.any(q > upper):
            raise RuntimeError(f"home posture {q} is outside the joint limits")
        return q

    def _rest_command(self, q: np.ndarray) -> np.ndarray:
        """Motor angles (rad) at which every series spring is relaxed at joint angles q."""
        tendon = np.concatenate([self._routing[0] @ q[0:2], self._routing[1] @ q[2:4]])
        return tendon / self.motor_pulley_radius

    # ------------------------------------------------------------------------------ task hooks
    def _reset_episode(self, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        # Random numbers are drawn in a fixed order and number, whatever is switched on and in
        # both control modes, so that a seed gives the same episode everywhere.
        u_goal = rng.uniform(size=2)
        self.goal = float((1.0 if u_goal[0] < 0.5 else -1.0) * (GOAL_CENTRE + GOAL_SPREAD * (2.0 * u_goal[1] - 1.0)))
        self.object_parameters = sample_parameters(rng, self.randomisation_ranges, self.domain_randomisation)
        u_noise = rng.uniform()
        self._editor.apply(self.object_parameters)

        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._finger_qpos] = self.home_q
        self.data.ctrl[self._actuators] = self._rest_command(self.home_q)
        self.controller.reset()
        self.action_law.reset()
        self.controller.set_setpoint(np.asarray(self.action_law.setpoint), self.k_max, self.k_max)
        self.simulation.reset_force_filter(0.0)
        self.simulation.reset_stats()
        mujoco.mj_forward(self.model, self.data)
        self.observer.reset(self.home_q)
        self._last_applied = np.zeros(self.action_space.shape[0])
        return self._observe(u_noise, control_failure=False)

    def _step_episode(self, action: np.ndarray, u: list[float], failed: bool
                      ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        applied = self._repeat_if_failed(failed, action)
        law_action = applied if self.stiffness else np.concatenate([applied, np.zeros(2)])
        x_d, k, k_lim = self.action_law.apply(law_action)
        if self.uncertainties.velocity_perturbation and self.simulation.force_true > GRASP_FORCE:
            self._qvel[self._object_dof] += VELOCITY_KICK * (2.0 * u[2] - 1.0)
        self.simulation.step(x_d, k, k_lim, self.n_control_cycles)

        obs, info = self._observe(u[1], control_failure=failed)
        # nufingers_reward for one step, in scalar arithmetic (compute_reward is the vectorised form)
        f_l, f_r = info["force_est"].tolist()
        dq = info["joint_motion"]
        reward = (
            (0.0 if info["is_success"] else -1.0)
            - self.force_weight * math.hypot(f_l, f_r)
            - self.motion_weight * math.sqrt(float(dq @ dq))
        )
        return obs, reward, False, False, info

    def _reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, force_est: np.ndarray,
                joint_motion: np.ndarray) -> np.ndarray:
        return nufingers_reward(achieved_goal, desired_goal, force_est, joint_motion,
                                self.success_threshold, self.force_weight, self.motion_weight)

    def _goal_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return goal_nufingers_reward(achieved_goal, desired_goal, self.success_threshold,
                                     self.force_weight, self.motion_weight)

    # ---------------------------------------------------------------------------- internals
    @property
    def object_angle(self) -> float:
        return float(self._qpos[self._object_qpos])

    @property
    def joint_angles(self) -> np.ndarray:
        return self._qpos[self._finger_qpos].copy()

    def _observe(self, u_noise: float, control_failure: bool) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        phi_true = self.object_angle
        noise = ANGLE_NOISE * (2.0 * u_noise - 1.0) if self.uncertainties.observation_noise else 0.0
        phi = phi_true + noise
        controller, simulation = self.controller, self.simulation
        force = controller.force_estimate   # a new array
        k, k_lim = controller.k, controller.k_lim
        vector, motion = self.observer.observe(self.joint_angles, phi, self.goal, force, k, k_lim)
        obs = {
            "observation": vector,
            "achieved_goal": np.array([phi]),
            "desired_goal": np.array([self.goal]),
        }
        if self.goal_includes_force:
            obs["achieved_goal"] = np.concatenate([[phi], force[0::2], motion])
            obs["desired_goal"] = np.concatenate([[self.goal], np.zeros(6)])
        force_true = simulation.force_true
        force_peak = max(simulation.force_true_peak, force_true)
        info = {
            "is_success": bool(abs(phi - self.goal) < self.success_threshold),
            "is_safe": force_peak < self.fragility_threshold,
            "force_est": force[0::2].copy(),   # the radial entries [F_l_L, F_l_R]
            "force_true": force_true,
            "force_true_peak": force_peak,
            "joint_motion": motion,
            "k": k,
            "k_lim": k_lim,
            "k_max": self.k_max,
            "object_angle": phi_true,
            "control_failure": bool(control_failure),
        }
        return obs, info
