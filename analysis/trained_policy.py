"""A trained policy in the env it was trained in, for the outcome analyses of this folder: its
control mode and env options, uncertainties on, as ``scape-eval`` runs it (whose episode seeds
start at ``EVAL_SEED``)."""
from __future__ import annotations

from typing import Callable

import gymnasium as gym
import numpy as np
import torch

EVAL_SEED = 10_000


class PolicyEnvError(Exception):
    pass


def policy_env(path: str, task: str) -> tuple[gym.Env, Callable[[dict], np.ndarray], dict]:
    """(env, greedy actor of an observation dict, the policy's metadata) of ``path``, a
    ``policy.pt`` of ``scape-train --env TASK``; PolicyEnvError names what is wrong with it."""
    import scape  # noqa: F401  (registers the envs)
    from scape.learner.export import PolicyLoadError, load_policy
    from scape.tasks import get_task

    try:
        policy, meta = load_policy(path)
    except PolicyLoadError as e:
        raise PolicyEnvError(str(e)) from None
    if meta.get("env") != task:
        raise PolicyEnvError(f"{path} is a policy of {meta.get('env')!r}, not of {task}")
    env = get_task(task).make(meta["control"], True, **(meta.get("env_kwargs") or {}))

    def act(obs: dict) -> np.ndarray:
        with torch.no_grad():
            return policy(torch.from_numpy(obs["observation"]),
                          torch.from_numpy(obs["desired_goal"])).numpy()
    return env, act, meta
