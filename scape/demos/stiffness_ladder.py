"""Stiffness experiences from position-control demonstrations, by replay (``--demo-rungs N``).

The paper's augmentation labels every position-control pair with k = k_lim = k_max: valid, but it
shows the learner one stiffness only, the one that breaks a fragile object. This rule shows it a
range without naming a stiffness for any task: each position-control episode is replayed in
simulation from its own initial state (``env.reset(seed=episode_seed)``, the recording's env
options) with its own actions, in stiffness control, at every rung of a ladder of held
stiffnesses, and every replay is kept with what really happened in it: its forces, rewards,
safety and success. The critic and the Q-filter then choose the stiffness per state.

The ladder is the same for every task in units of k_max: ``rungs`` values geometric from 1 (the
top rung: the paper's augmentation, replayed) down to the task's k_lim floor (the controller's
``k_lim_min / k_max``, the env's ``k_lim_floor``; 1/25 for every task here): 1, 0.447, 0.2, 0.089, 0.04 with 5 rungs.
k starts at k_max after a reset and is driven to the rung at the command's own rate
(:class:`scape.demos.recording.HeldStiffness`), as a stiffness-control episode would be.
"""
from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from scape.demos.recording import HeldStiffness, Policy, record_episode
from scape.demos.schema import DemoSet

DEFAULT_RUNGS = 5


def stiffness_ladder(floor: float, rungs: int = DEFAULT_RUNGS) -> tuple[float, ...]:
    """``rungs`` held stiffnesses (fractions of k_max), geometric from 1 down to ``floor``."""
    if not 0.0 < floor <= 1.0:
        raise ValueError(f"the ladder's floor must be in (0, 1] k_max, got {floor!r}")
    if rungs < 1:
        raise ValueError(f"a ladder needs at least one rung, got {rungs}")
    if rungs == 1:
        return (1.0,)
    return tuple(float(floor ** (i / (rungs - 1))) for i in range(rungs))


@dataclass(frozen=True)
class ActionReplay:
    """A recorded episode's actions, played back open loop."""
    actions: np.ndarray   # (T, d_act)

    def start(self) -> Policy:
        steps = iter(self.actions)

        def act(obs: dict, info: dict) -> np.ndarray:
            return next(steps)
        return act


def replay_on_ladder(demos: DemoSet, rungs: int = DEFAULT_RUNGS) -> DemoSet:
    """Every episode of the position-control set ``demos`` replayed at every rung of the ladder
    (module docstring), rung by rung: ``len(demos) * rungs`` stiffness-control episodes."""
    control = demos.metadata.get("control")
    if control != "position":
        raise ValueError(f"only position-control demos can be replayed on the ladder "
                         f"(metadata control = {control!r})")
    meta = demos.metadata
    if "env_id" not in meta:
        raise ValueError("these demonstrations do not name their env (metadata env_id)")
    kwargs = {**dict(meta.get("env_kwargs") or {}), "control": "stiffness",
              "uncertainties": meta.get("uncertainties", False)}   # as recorded
    env = gym.make(meta["env_id"], **kwargs)
    try:
        ladder = stiffness_ladder(env.unwrapped.k_lim_floor, rungs)
        episodes, successes = [], []
        for stiffness in ladder:
            for seed, actions in zip(demos.episode_seed, demos.actions):
                script = HeldStiffness(ActionReplay(actions), stiffness)
                episode, success = record_episode(env, int(seed), script, demos.horizon,
                                                  keys=tuple(demos.info))
                episodes.append(episode)
                successes.append(success)
    finally:
        env.close()
    stacked = {k: np.stack([e[k] for e in episodes]) for k in episodes[0]}
    seeds = np.tile(demos.episode_seed, len(ladder))
    metadata = dict(meta, control="stiffness", augmented_from="position",
                    stiffness_ladder=list(ladder),
                    ladder_successes=[int(sum(successes[i * len(demos):(i + 1) * len(demos)]))
                                      for i in range(len(ladder))])
    return DemoSet.from_arrays(dict(stacked, episode_seed=seeds), metadata)


def rung_of_episodes(demos: DemoSet) -> np.ndarray:
    """The held stiffness (fraction of k_max) of each episode of a set made by
    :func:`replay_on_ladder`."""
    ladder = demos.metadata.get("stiffness_ladder")
    if not ladder:
        raise ValueError("these demonstrations were not replayed on a stiffness ladder")
    return np.repeat(np.asarray(ladder), len(demos) // len(ladder))
