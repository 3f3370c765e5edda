"""A trained policy under the learner's exploration: which part of it loses the task.

    python analysis/exploration_outcomes.py POLICY.pt [--episodes 40]

The policy acts greedily, with the Gaussian noise of methods with demonstrations (std 0.1 on
every entry), with their 10 % uniform random actions, with both (the exploration episodes of
training), and with both but the random actions drawing the stiffness entries only
(``--random-scope stiffness``); episodes from seed 30000, uncertainties on. Prints how many
reach the goal and how many stay safe.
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

    from scape.learner.ddpg_bc import explored
    from scape.learner.presets import Stage

    task = json.loads(torch.jit.load(args.policy).metadata_json)["env"]
    try:
        env, act, meta = policy_env(args.policy, task)
    except PolicyEnvError as error:
        sys.exit(f"exploration_outcomes: {error}")
    stage, rng = Stage(), np.random.default_rng(0)
    T, n = int(env.spec.max_episode_steps), int(meta["action_dim"])
    drawn_stiffness = 2 if meta["control"] == "stiffness" else n
    for noise, random, drawn in ((0.0, 0.0, n), (stage.noise_eps, 0.0, n),
                                 (0.0, stage.random_eps, n), (stage.noise_eps, stage.random_eps, n),
                                 (stage.noise_eps, stage.random_eps, drawn_stiffness)):
        reached = safe = 0
        for episode in range(args.episodes):
            obs, info = env.reset(seed=30_000 + episode)
            intact = True
            for _ in range(T):
                action = explored(act(obs), rng, noise, random, 0 if drawn == n else drawn)
                obs, _, _, _, info = env.step(action)
                intact &= bool(info["is_safe"])
            reached += bool(info["is_success"])
            safe += intact
        what = "" if drawn == n else " (of the stiffness entries)"
        print(f"noise {noise:g}, random actions {random:.0%}{what}: {reached}/{args.episodes} "
              f"at the goal, {safe} intact")


if __name__ == "__main__":
    main()
