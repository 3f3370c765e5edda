"""What every task env shares: the Gym skeleton (reset, step, spaces, the reward wrapper), its
control mode, its uncertainties, its off-screen view, and the checks of the numbers it is made
with (one-line ``ValueError``s, never a silent clip)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from scape.tasks.reward_info import reward_info_arrays
from scape.tasks.scene_view import SceneView
from scape.tasks.uncertainties import CONTROL_FAILURE_PROBABILITY, Uncertainties, checked_action

CONTROLS = ("stiffness", "position")
RENDER_MODES = (None, "rgb_array")
# What the C++ law's force estimate reads (ControllerConfig.force_estimate, docs/controller.md):
# the spring's deflection (default) or the force the law commands (the authors' reading).
FORCE_ESTIMATES = ("deflection", "commanded")


def require_positive(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is finite and > 0."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def require_non_negative(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is finite and >= 0."""
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def require_choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    """``value``, or a ValueError naming ``name`` and the choices unless it is one of them."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


class TaskEnv(gym.Env):
    """Base of the task envs: it owns the Gym skeleton, a task writes hooks (as dm_control's base
    owns step and reset).

    The base owns ``reset`` (Gymnasium's seeding, then the task's :meth:`_reset_episode`),
    ``step`` (the reset guard, the action check, the fixed-count random draws of the step, the
    control-failure draw, then the task's :meth:`_step_episode`), the spaces
    (:meth:`_init_spaces`) and ``compute_reward`` (the info arrays of ``reward_info_shapes``
    into the task's vectorised :meth:`_reward`, or :meth:`_goal_reward` for a task whose goal
    holds the force, ``goal_includes_force``). Helpers a task may use: :meth:`_stiffness_action`
    (the k, k_lim integrator), :meth:`_repeat_if_failed` (control failure), the controller
    reset, the physics state.

    A subclass calls :meth:`_init_task` first in its constructor, sets ``self._view`` (a
    :class:`SceneView`) and ``self.data`` once its model is built, and calls :meth:`_init_spaces`.
    """

    _view: SceneView
    data: object
    # info entries compute_reward reads, with their per-step shapes (stored with transitions)
    reward_info_shapes: dict[str, tuple[int, ...]] = {}
    step_draws: int = 1            # U(0, 1) numbers drawn every step; the first: control failure
    goal_includes_force: bool = False

    @property
    def reward_info_keys(self) -> tuple[str, ...]:
        return tuple(self.reward_info_shapes)

    def _init_task(self, control: str, uncertainties: bool | Mapping[str, bool] | Uncertainties,
                   render_mode: str | None) -> None:
        if control not in CONTROLS:
            raise ValueError(f"control must be 'stiffness' or 'position', got {control!r}")
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.control = control
        self.stiffness = control == "stiffness"
        self.uncertainties = Uncertainties.from_arg(uncertainties)
        self.render_mode = render_mode
        self._has_reset = False

    def _init_spaces(self, n_observation: int, n_goal: int, n_action: int) -> None:
        box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)  # noqa: E731
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_action,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": box(n_observation),
                                              "achieved_goal": box(n_goal),
                                              "desired_goal": box(n_goal)})

    # ------------------------------------------------------------------------------- Gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        result = self._reset_episode(self.np_random)
        self._has_reset = True
        return result

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        a = checked_action(action, self.action_space.shape[0], self.control)
        u = self.np_random.random(self.step_draws).tolist()   # a fixed count, whatever is on
        failed = self.uncertainties.control_failure and u[0] < CONTROL_FAILURE_PROBABILITY
        return self._step_episode(a, u, failed)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                       info: Mapping[str, Any] | Any) -> np.ndarray | float:
        """Vectorised reward for HER. ``info``: a dict of arrays (``reward_info_shapes``) or a
        sequence of per-step info dicts (Stable-Baselines3's HerReplayBuffer: it needs
        ``copy_info_dict=True``). With the force in the goal the info is not read."""
        if self.goal_includes_force:
            reward = self._goal_reward(achieved_goal, desired_goal)
        else:
            arrays = reward_info_arrays(info, self.reward_info_shapes, np.shape(desired_goal)[:-1])
            reward = self._reward(achieved_goal, desired_goal, *arrays)
        return float(reward) if np.ndim(reward) == 0 else reward

    def _step_reward(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> float:
        """The reward of one step: ``compute_reward`` on this step's goals and info."""
        achieved, desired = obs["achieved_goal"], obs["desired_goal"]
        if self.goal_includes_force:
            return float(self._goal_reward(achieved, desired))
        return float(self._reward(achieved, desired, *(info[k] for k in self.reward_info_shapes)))

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self._view.render(self.data)

    def close(self) -> None:
        self._view.close()

    # ------------------------------------------------------------------------- task hooks
    def _reset_episode(self, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode from the env's seeded generator; the first (obs, info)."""
        raise NotImplementedError

    def _step_episode(self, action: np.ndarray, u: list[float], failed: bool
                      ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One policy step of the checked ``action``; ``u``: this step's ``step_draws`` U(0, 1)
        numbers (u[0] decided ``failed``, the control failure)."""
        raise NotImplementedError

    def _reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                *info_arrays: np.ndarray) -> np.ndarray:
        """The vectorised reward from the goals and the info arrays of ``reward_info_shapes``."""
        raise NotImplementedError

    def _goal_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """The vectorised reward of the force-in-the-goal layout."""
        raise NotImplementedError

    # ---------------------------------------------------------------------------- helpers
    def _init_stiffness_command(self) -> None:
        """The task's k, k_lim integrator (the C++ ``StiffnessCommand``), with the limits of its
        controller: k_max and k_lim_min are read from one place, the controller's config."""
        from scape import _core

        self.stiffness_command = _core.StiffnessCommand(k_max=self.controller.k_max,
                                                        k_lim_min=self.controller.k_lim_min)

    @property
    def k_lim_floor(self) -> float:
        """The lowest k_lim in units of k_max (the controller's k_lim_min / k_max)."""
        return float(self.controller.k_lim_min / self.controller.k_max)

    def _stiffness_action(self, action: np.ndarray | list[float]) -> tuple[float, float]:
        """(k, k_lim) after this action: its last two entries through the task's C++
        ``StiffnessCommand`` in stiffness control, k = k_lim = k_max in position control."""
        if self.stiffness:
            return self.stiffness_command.apply(float(action[-2]), float(action[-1]))
        return self.k_max, self.k_max

    def _repeat_if_failed(self, failed: bool, fresh: tuple) -> tuple:
        """Control failure: the part of the command applied last time, else ``fresh`` (kept as
        the last applied)."""
        if failed:
            return self._last_applied
        self._last_applied = fresh
        return fresh

    def _reset_controller(self) -> None:
        """The C++ controller, the stiffness integrator and the loop's filter and statistics."""
        self.controller.reset()
        self.stiffness_command.reset()
        self.simulation.reset_force_filter(0.0)
        self.simulation.reset_stats()

    def _physics_state(self) -> np.ndarray:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return state

    def _restore_physics_state(self, state: np.ndarray) -> None:
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
