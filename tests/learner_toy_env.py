"""A small goal-conditioned env for the learner's tests: a 1-D point pushed towards a goal.

It mirrors the NuFingers contract at toy scale: dict observations, a vectorised
``compute_reward(achieved_goal, desired_goal, info)`` whose penalty depends on per-step info
(``force_est``, ``joint_motion``) and never on the goal, ``is_success`` / ``is_safe`` per step, and
two control modes. With ``control="stiffness"`` the action has two more entries (changes of k and
k_lim, as in the paper) and the observation ends with [k, k_lim]. The "force" of a push is k * a0, so
a position-control demonstration (k = 1, full pushes) is unsafe, and a stiffness policy can lower k.
"""
from __future__ import annotations

from dataclasses import dataclass

import gymnasium
import numpy as np
from gymnasium import spaces

from scape.demos import DemoSet, record_demos
from scape.tasks import Task, register_task

T_TOY = 15
TOY_ID = "tests/PointPush-v0"
GOAL_TOL = 0.1
FORCE_LIMIT = 0.8


@dataclass(frozen=True)
class ToyUncertainties:
    """The toy has no uncertainties to randomise; the flag is kept as the recorder reads it."""
    on: bool

    def as_dict(self) -> dict[str, bool]:
        return {"toy": self.on}


class PointPushEnv(gymnasium.Env):
    metadata = {"render_modes": []}
    k_lim_floor = 0.04
    reward_info_keys = ("force_est", "joint_motion")

    def __init__(self, control: str = "stiffness", force_penalty: bool = True,
                 uncertainties: bool = True):
        if control not in ("stiffness", "position"):
            raise ValueError(control)
        self.control = control
        self.alpha = 0.1 if force_penalty else 0.0
        self.uncertainties = ToyUncertainties(bool(uncertainties))
        self.dt = 0.1
        n_act = 3 if control == "stiffness" else 1
        n_obs = 4 if control == "stiffness" else 2
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        box = lambda n: spaces.Box(-np.inf, np.inf, (n,), np.float64)  # noqa: E731
        self.observation_space = spaces.Dict(
            {"observation": box(n_obs), "achieved_goal": box(1), "desired_goal": box(1)})

    def _obs(self):
        o = [self.x, self.goal - self.x]
        if self.control == "stiffness":
            o += [self.k, self.k_lim]
        return {"observation": np.array(o), "achieved_goal": np.array([self.x]),
                "desired_goal": np.array([self.goal])}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        r = self.np_random
        self.x = float(r.uniform(-0.8, 0.8))
        self.goal = float(np.clip(self.x + r.choice([-1, 1]) * r.uniform(0.3, 0.7), -0.9, 0.9))
        self.k = self.k_lim = 1.0
        return self._obs(), {"k": self.k, "k_lim": self.k_lim, "k_max": 1.0}

    def compute_reward(self, achieved_goal, desired_goal, info):
        d = np.abs(np.asarray(achieved_goal)[..., 0] - np.asarray(desired_goal)[..., 0])
        force = np.linalg.norm(np.asarray(info["force_est"]), axis=-1)
        motion = np.linalg.norm(np.asarray(info["joint_motion"]), axis=-1)
        return -(d > GOAL_TOL).astype(np.float64) - self.alpha * force - 0.0 * motion

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64), -1, 1)
        if self.control == "stiffness":
            self.k_lim = float(np.clip(self.k_lim + 0.2 * a[2], 0.04, 1.0))
            self.k = float(np.clip(self.k + 0.2 * a[1], 0.0, self.k_lim))
        push = a[0]
        dx = 0.15 * push * (0.5 + 0.5 * self.k)
        self.x = float(np.clip(self.x + dx, -1.0, 1.0))
        force = self.k * push
        info = {"force_est": np.array([force, 0.0]), "force_true": np.array([force, 0.0]),
                "joint_motion": np.array([dx, 0.0, 0.0, 0.0]), "k": self.k, "k_lim": self.k_lim,
                "k_max": 1.0}
        obs = self._obs()
        info["is_success"] = bool(abs(self.x - self.goal) < GOAL_TOL)
        info["is_safe"] = bool(abs(force) < FORCE_LIMIT)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, False, info


def make_toy(control: str, force_penalty: bool = True, **options):
    return gymnasium.wrappers.TimeLimit(PointPushEnv(control, force_penalty, **options), T_TOY)


@dataclass(frozen=True)
class ToyPushScript:
    """Push at full speed towards the goal, ignoring the force (like the paper's scripts), after
    ``ramp`` steps of a growing push (the approach of the real tasks' scripts, in which a held
    stiffness settles)."""
    gain: float = 15.0
    ramp: int = 3

    def start(self):
        steps = iter(range(1 << 30))

        def act(obs, info):
            scale = min(1.0, next(steps) / self.ramp)
            return np.array([scale * np.clip(self.gain * obs["observation"][1], -1, 1)])
        return act


def record_toy_demos(n: int, seed: int, uncertainties: bool = False,
                     held_stiffness: float | None = None, keep_failures: bool = False) -> DemoSet:
    """Scripted demos through the library's recorder: position control, or held at a stiffness."""
    return record_demos(TOY_ID, "v0", ToyPushScript(), n=n, seed=seed, uncertainties=uncertainties,
                        held_stiffness=held_stiffness, keep_failures=keep_failures)


def register_toy() -> Task:
    task = Task(name="toy", gym_id=TOY_ID, version="v0", sr_ref=0.65, k_max=1.0,
                steps=10 * T_TOY, make=make_toy, record_demos=record_toy_demos)
    register_task(task, entry_point="learner_toy_env:PointPushEnv", max_episode_steps=T_TOY)
    return task
