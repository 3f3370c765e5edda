"""A trained policy under the learner's exploration: which part of it loses the task.

    python analysis/exploration_outcomes.py POLICY.pt [--episodes 40]

The policy acts greedily, with the Gaussian noise of methods with demonstrations (std 0.1 on
every entry), with their 10 % uniform random actions, and with both (the exploration episodes
of training); episodes from seed 30000, uncertainties on. Prints how many reach the goal.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from trained_policy import PolicyEnvError, policy_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--episodes", type=int, default=40)
    args = parser.parse_args()
    import torch

    from scape.learner.presets import Stage

    task = json.loads(torch.jit.load(args.policy).metadata_json)["env"]
    try:
        env, act, meta = policy_env(args.policy, task)
    except PolicyEnvError as error:
        sys.exit(f"exploration_outcomes: {error}")
    stage, rng = Stage(), np.random.default_rng(0)
    T, n = int(env.spec.max_episode_steps), int(meta["action_dim"])
    for noise, random in ((0.0, 0.0), (stage.noise_eps, 0.0), (0.0, stage.random_eps),
                          (stage.noise_eps, stage.random_eps)):
        reached = 0
        for episode in range(args.episodes):
            obs, info = env.reset(seed=30_000 + episode)
            for _ in range(T):
                action = np.clip(act(obs) + noise * rng.standard_normal(n), -1.0, 1.0)
                if rng.random() < random:
                    action = rng.uniform(-1.0, 1.0, n)
                obs, _, _, _, info = env.step(action)
            reached += bool(info["is_success"])
        print(f"noise {noise:g}, random actions {random:.0%}: {reached}/{args.episodes} at the goal")


if __name__ == "__main__":
    main()
