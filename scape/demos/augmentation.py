"""SCAPE's augmentation: position-control demonstrations become stiffness-control ones.

A position servo moves with its passive stiffness, so a position-control pair (s, a) is also a
valid stiffness-control pair (s', a') in which the stiffness was k = k_lim = k_max throughout:
s' = [s, k/k_max = 1, k_lim/k_max = 1] and a' = [a, Δk = 0, Δk_lim = 0]. The observation and action
layouts of ``control="stiffness"`` put these entries last, so the augmented arrays are what the
stiffness environment would have produced (a test replays them and checks it).
"""
from __future__ import annotations

import numpy as np

from scape.demos.schema import DemoSet


def augment_to_stiffness(demos: DemoSet) -> DemoSet:
    control = demos.metadata.get("control")
    if control != "position":
        raise ValueError(f"only position-control demos can be augmented (metadata control = {control!r})")
    obs, actions = demos.obs, demos.actions
    stiffness = np.ones(obs.shape[:-1] + (2,), dtype=obs.dtype)  # [k, k_lim] / k_max
    zeros = np.zeros(actions.shape[:-1] + (2,), dtype=actions.dtype)  # [Δk, Δk_lim]
    metadata = dict(demos.metadata, control="stiffness", augmented_from="position")
    return DemoSet(
        obs=np.concatenate([obs, stiffness], axis=-1),
        achieved_goal=demos.achieved_goal.copy(),
        desired_goal=demos.desired_goal.copy(),
        actions=np.concatenate([actions, zeros], axis=-1),
        rewards=demos.rewards.copy(),
        info={k: v.copy() for k, v in demos.info.items()},
        episode_seed=demos.episode_seed.copy(),
        metadata=metadata,
    )
