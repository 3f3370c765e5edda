"""The per-step info that a task's ``compute_reward`` reads, in either form HER code passes it.

SCAPE's safety penalty depends on forces, which are not part of the goal (the paper's HER never
relabels them), so ``compute_reward(achieved_goal, desired_goal, info)`` reads them from the info
of each transition. Two forms arrive: this project's learner passes a dict of stacked arrays;
Stable-Baselines3's ``HerReplayBuffer`` passes a sequence of per-step info dicts, which are empty
unless it was made with ``replay_buffer_kwargs=dict(copy_info_dict=True)``. An empty info is
refused with a message that says so, never read as zero force.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


class MissingRewardInfo(KeyError):
    """``compute_reward`` got info without the entries the reward needs."""

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return str(self.args[0])


def _missing(key: str) -> MissingRewardInfo:
    return MissingRewardInfo(
        f"compute_reward needs info['{key}'] (the safety penalty reads the per-step force "
        "estimate, which is not part of the goal); Stable-Baselines3's HerReplayBuffer passes "
        "empty info dicts unless it is made with replay_buffer_kwargs=dict(copy_info_dict=True)")


def reward_info_arrays(info: Mapping[str, Any] | Any, shapes: dict[str, tuple[int, ...]],
                       batch_shape: tuple[int, ...]) -> list[np.ndarray]:
    """The arrays ``info[key]`` reshaped to ``batch_shape + shapes[key]``, in the order of
    ``shapes``, from a dict of arrays or a sequence of per-step dicts."""
    out = []
    if isinstance(info, Mapping):
        for key, shape in shapes.items():
            if key not in info:
                raise _missing(key)
            out.append(np.asarray(info[key], np.float64).reshape(batch_shape + shape))
        return out
    infos = list(np.asarray(info, dtype=object).reshape(-1))
    for key, shape in shapes.items():
        if not infos or any(not isinstance(i, Mapping) or key not in i for i in infos):
            raise _missing(key)
        stacked = np.stack([np.asarray(i[key], np.float64) for i in infos])
        out.append(stacked.reshape(batch_shape + shape))
    return out
