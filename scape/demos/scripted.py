"""Scripted position-control demonstrations for NuFingers (after the authors' script, B.3.6).

The script completes the kinematic task with no regard for fragility, in three stages:

1. squeeze: ``a = (squeeze_action, 0)`` until the ground-truth grasp force exceeds
   ``contact_force``;
2. rotate: ``a = (0, sign(phi_goal - phi))`` until ``|phi_goal - phi| < rotate_tolerance``;
3. close fully and hold: ``a = (-1, clip(hold_gain (phi_goal - phi), -1, 1))`` to the end.

The authors' constants are (-0.1, 2 N) for stage 1, (-0.8, 0.7 sign) for stage 2 and (-1, 0) for
stage 3. They suit a stiff position servo; with the series-elastic model here the squeeze builds force
slowly (about 34 N/m radially), a radial push while rotating wedges the fingers against the faces,
and holding the tangential set-point lets the bands turn the object back. The constants below were
tuned so that most episodes succeed (docs/nufingers_env.md gives the rates). Only successful episodes
are kept (final |phi_goal - phi| < the env's success threshold).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, is_dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from scape.demos.schema import INFO_KEYS, DemoSet
from scape.envs.nufingers import ENV_ID, ENV_VERSION


@dataclass(frozen=True)
class NuFingersDemoScript:
    squeeze_action: float = -0.5
    contact_force: float = 1.0  # N, filtered ground truth
    rotate_radial: float = 0.0
    rotate_tangential: float = 1.0
    rotate_tolerance: float = 0.01  # rad
    hold_radial: float = -1.0
    hold_gain: float = 5.0  # per rad

    def action(self, stage: int, error: float) -> np.ndarray:
        if stage == 0:
            return np.array([self.squeeze_action, 0.0])
        if stage == 1:
            return np.array([self.rotate_radial, self.rotate_tangential * np.sign(error)])
        return np.array([self.hold_radial, float(np.clip(self.hold_gain * error, -1.0, 1.0))])

    def next_stage(self, stage: int, error: float, force_true: float) -> int:
        if stage == 0 and force_true > self.contact_force:
            return 1
        if stage == 1 and abs(error) < self.rotate_tolerance:
            return 2
        return stage


def record_episode(
    env: gym.Env, seed: int, script: NuFingersDemoScript, horizon: int
) -> tuple[dict[str, np.ndarray], bool]:
    """Runs the script for ``horizon`` steps from ``env.reset(seed=seed)``; returns the episode
    arrays and whether it ended at the goal."""
    obs, info = env.reset(seed=seed)
    observations, achieved, desired = [obs["observation"]], [obs["achieved_goal"]], [obs["desired_goal"]]
    actions, rewards = [], []
    infos: dict[str, list[Any]] = {k: [] for k in INFO_KEYS}
    stage = 0
    for _ in range(horizon):
        error = float(obs["desired_goal"][0] - obs["achieved_goal"][0])
        stage = script.next_stage(stage, error, info["force_true"])
        action = script.action(stage, error)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs["observation"])
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        actions.append(action)
        rewards.append(reward)
        for k in INFO_KEYS:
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


def record_demos(
    n: int = 25,
    seed: int = 0,
    uncertainties: bool | dict[str, bool] = False,
    script: NuFingersDemoScript | None = None,
    max_attempts: int | None = None,
    keep_failures: bool = False,
    **env_kwargs: Any,
) -> DemoSet:
    """Records ``n`` scripted position-control episodes of ``scape/NuFingers-v0``.

    Attempt j resets with seed ``seed + j``. Only successful episodes are kept unless
    ``keep_failures``. Uncertainties are off by default, as in the authors' demos; domain
    randomisation is on. Raises RuntimeError when ``max_attempts`` (default 4 n) run out.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    script = script or NuFingersDemoScript()
    max_attempts = max_attempts or 4 * n
    kwargs = dict(env_kwargs, control="position", uncertainties=uncertainties)
    env = gym.make(ENV_ID, **kwargs)
    horizon = int(env.spec.max_episode_steps)
    episodes, seeds = [], []
    attempts = 0
    try:
        while len(episodes) < n:
            if attempts >= max_attempts:
                raise RuntimeError(
                    f"only {len(episodes)} of {n} scripted demos succeeded in {attempts} attempts"
                )
            episode, success = record_episode(env, seed + attempts, script, horizon)
            if success or keep_failures:
                episodes.append(episode)
                seeds.append(seed + attempts)
            attempts += 1
    finally:
        env.close()
    stacked = {k: np.stack([e[k] for e in episodes]) for k in episodes[0]}
    unc = env.unwrapped.uncertainties.as_dict()
    metadata = {
        "env_id": ENV_ID,
        "env_version": ENV_VERSION,
        "control": "position",
        "seed": seed,
        "uncertainties": unc,
        "env_kwargs": {
            k: asdict(v) if is_dataclass(v) else v
            for k, v in kwargs.items()
            if k not in ("control", "uncertainties")
        },
        "script": asdict(script),
        "attempts": attempts,
        "successes_kept_only": not keep_failures,
        "horizon": horizon,
    }
    return DemoSet.from_arrays(dict(stacked, episode_seed=np.array(seeds, dtype=np.int64)), metadata)
