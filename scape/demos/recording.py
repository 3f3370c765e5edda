"""Recording scripted position-control demonstrations of any task.

A task supplies a *script*: an object whose ``start()`` returns a fresh policy
``act(obs, info) -> action`` for one episode (it may keep state, e.g. a stage machine), and whose
constants are a dataclass (stored in the file's metadata). This module runs it on the task's env in
position control and keeps the successful episodes. As a diagnostic beside the paper's
augmentation (which gives the demonstrations k = k_max), :class:`HeldStiffness` plays the same
script in stiffness control with k held at a chosen fraction of k_max.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, is_dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from scape import _core
from scape.demos.schema import PAPER_DEMOS, REQUIRED_INFO_KEYS, DemoSet

Policy = Callable[[dict[str, np.ndarray], dict[str, Any]], np.ndarray]


class DemoScript(Protocol):
    def start(self) -> Policy: ...


# Change of k/k_max per policy step and unit of a_k: the rule of every task's stiffness command.
STIFFNESS_RATE = _core.StiffnessCommand(k_max=1.0).rate


@dataclass(frozen=True)
class StiffnessExploration:
    """Exploration noise the demonstrator plays on its stiffness entries while it holds a
    stiffness (noise injection into the supervisor, DART: Laskey et al. 2017): Gaussian noise of
    std ``noise`` on [a_k, a_klim], and with probability ``random`` per step uniform ones instead.
    The held stiffness is a feedback law, so the next steps bring k back, and the episodes show
    the learner states with k off the held value and the actions that restore it; the episodes
    keep the actions applied. ``seed`` seeds the noise of a recording (episode after episode)."""
    noise: float
    random: float
    seed: int = 0

    def __post_init__(self) -> None:
        if not (0.0 <= self.noise and 0.0 <= self.random <= 1.0):
            raise ValueError(f"stiffness exploration needs noise >= 0 and 0 <= random <= 1, got "
                             f"{self.noise!r}, {self.random!r}")


@dataclass(frozen=True)
class HeldStiffness:
    """A position-control script played in stiffness control: the script's action, then
    a_k driving k to ``stiffness`` k_max within the first steps and holding it there, and
    a_klim holding k_lim at k_max; with ``exploration``, its noise on those two entries."""
    script: DemoScript
    stiffness: float   # fraction of k_max, in (0, 1]
    exploration: StiffnessExploration | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.stiffness <= 1.0:
            raise ValueError(f"the held stiffness must be in (0, 1] k_max, got {self.stiffness!r}")
        seed = 0 if self.exploration is None else self.exploration.seed
        object.__setattr__(self, "_rng", np.random.default_rng(seed))

    def start(self) -> Policy:
        act, explore, rng = self.script.start(), self.exploration, self._rng

        def held(obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
            k, k_lim = info["k"] / info["k_max"], info["k_lim"] / info["k_max"]
            stiffness = np.clip(np.array([self.stiffness - k, 1.0 - k_lim]) / STIFFNESS_RATE,
                                -1.0, 1.0)
            if explore is not None:
                stiffness = np.clip(stiffness + explore.noise * rng.standard_normal(2), -1.0, 1.0)
                if rng.random() < explore.random:
                    stiffness = rng.uniform(-1.0, 1.0, 2)
            return np.append(act(obs, info), stiffness)
        return held


def recorded_info_keys(env: gym.Env) -> tuple[str, ...]:
    """The info entries a demonstration keeps: what the reward reads, and the success flags."""
    return tuple(getattr(env.unwrapped, "reward_info_keys", ())) + REQUIRED_INFO_KEYS


def record_episode(env: gym.Env, seed: int, script: DemoScript, horizon: int,
                   keys: tuple[str, ...] | None = None) -> tuple[dict[str, np.ndarray], bool]:
    """Runs the script for ``horizon`` steps from ``env.reset(seed=seed)``; returns the episode
    arrays (named as in the file) and whether it ended at the goal. ``keys``: the info entries
    kept (default :func:`recorded_info_keys`)."""
    keys = recorded_info_keys(env) if keys is None else keys
    act = script.start()
    obs, info = env.reset(seed=seed)
    observations, achieved, desired = [obs["observation"]], [obs["achieved_goal"]], [obs["desired_goal"]]
    actions, rewards = [], []
    infos: dict[str, list[Any]] = {k: [] for k in keys}
    for _ in range(horizon):
        action = np.asarray(act(obs, info), dtype=np.float64)
        obs, reward, terminated, _, info = env.step(action)
        observations.append(obs["observation"])
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        actions.append(action)
        rewards.append(reward)
        for k in keys:
            infos[k].append(info[k])
        if terminated:
            break
    episode = {
        "obs": np.array(observations),
        "achieved_goal": np.array(achieved),
        "desired_goal": np.array(desired),
        "actions": np.array(actions),
        "rewards": np.array(rewards),
        **{"info_" + k: np.array(v) for k, v in infos.items()},
    }
    return episode, bool(info["is_success"])


def record_demos(gym_id: str, env_version: int | str, script: DemoScript, n: int = PAPER_DEMOS, seed: int = 0,
                 uncertainties: bool | dict[str, bool] = False, max_attempts: int | None = None,
                 keep_failures: bool = False, held_stiffness: float | None = None,
                 stiffness_exploration: StiffnessExploration | None = None,
                 **env_kwargs: Any) -> DemoSet:
    """Records ``n`` scripted position-control episodes of the env ``gym_id`` (with
    ``held_stiffness`` K: stiffness-control episodes of the script at k = K k_max, see
    :class:`HeldStiffness`, with ``stiffness_exploration`` played on the stiffness entries).

    Attempt j resets with seed ``seed + j``. Only successful episodes are kept unless
    ``keep_failures``. Uncertainties are off by default, as in the authors' demos. Raises
    ValueError for n < 1 and RuntimeError when ``max_attempts`` (default 4 n) run out.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"the number of demonstrations must be an integer >= 1, got {n!r}")
    max_attempts = max_attempts or 4 * n
    constants = asdict(script) if is_dataclass(script) else {}
    control = "position"
    if held_stiffness is not None:
        script = HeldStiffness(script, float(held_stiffness), stiffness_exploration)
        control = "stiffness"
    elif stiffness_exploration is not None:
        raise ValueError("stiffness exploration needs a held stiffness (position control has no "
                         "stiffness entries)")
    kwargs = dict(env_kwargs, control=control, uncertainties=uncertainties)
    env = gym.make(gym_id, **kwargs)
    horizon = int(env.spec.max_episode_steps)
    episodes, seeds = [], []
    attempts = 0
    try:
        while len(episodes) < n:
            if attempts >= max_attempts:
                raise RuntimeError(
                    f"only {len(episodes)} of {n} scripted demos succeeded in {attempts} attempts")
            episode, success = record_episode(env, seed + attempts, script, horizon)
            if success or keep_failures:
                episodes.append(episode)
                seeds.append(seed + attempts)
            attempts += 1
        unc = env.unwrapped.uncertainties.as_dict()
    finally:
        env.close()
    stacked = {k: np.stack([e[k] for e in episodes]) for k in episodes[0]}
    metadata = {
        "env_id": gym_id,
        "env_version": env_version,
        "control": control,
        **({} if held_stiffness is None else {"held_stiffness": float(held_stiffness)}),
        **({} if stiffness_exploration is None else
           {"stiffness_exploration": asdict(stiffness_exploration)}),
        "seed": seed,
        "uncertainties": unc,
        "env_kwargs": {k: asdict(v) if is_dataclass(v) else v
                       for k, v in kwargs.items() if k not in ("control", "uncertainties")},
        "script": constants,
        "attempts": attempts,
        "successes_kept_only": not keep_failures,
        "horizon": horizon,
    }
    return DemoSet.from_arrays(dict(stacked, episode_seed=np.array(seeds, dtype=np.int64)), metadata)
