"""How a Block policy's evaluation episodes end: success, never lifted, dropped, or carried but
not to the goal (docs/block_env.md, the screen). The env is made as the policy was trained
(its env options), uncertainties on, episode seeds from 10000 as scape-eval's.

    .venv/bin/python analysis/block_grasp_outcomes.py RUN/policy.pt [--episodes 20]
"""
from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from trained_policy import EVAL_SEED, PolicyEnvError, policy_env

LIFTED = 0.02    # m above the resting height: the block is off the table
ON_TABLE = 0.01  # m: back on the table at the end


def episode_outcome(env, act, seed: int) -> tuple[str, float, float]:
    """(outcome, final distance to the goal in m, mean k in N/m) of one greedy episode."""
    obs, info = env.reset(seed=seed)
    rest_z, lifted, broken, ks = float(info["object_position"][2]), False, False, []
    for _ in range(env.spec.max_episode_steps):
        obs, _, _, _, info = env.step(act(obs))
        lifted |= float(info["object_position"][2]) > rest_z + LIFTED
        broken |= not info["is_safe"]
        ks.append(float(info["k"]))
    distance = float(np.linalg.norm(info["object_position"] - env.unwrapped.goal))
    if info["is_success"]:
        outcome = "success, broken" if broken else "success"
    elif not lifted:
        outcome = "never lifted"
    elif float(info["object_position"][2]) < rest_z + ON_TABLE:
        outcome = "lifted, dropped"
    else:
        outcome = "carried, not at the goal"
    return outcome, distance, float(np.mean(ks))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policy")
    p.add_argument("--episodes", type=int, default=20)
    args = p.parse_args()
    try:
        env, act, _ = policy_env(args.policy, "block")
    except PolicyEnvError as e:
        p.error(str(e))
    counts: Counter[str] = Counter()
    for i in range(args.episodes):
        outcome, distance, mean_k = episode_outcome(env, act, EVAL_SEED + i)
        counts[outcome] += 1
        print(f"episode {i:2d}: {outcome:26s} goal distance {distance:.3f} m, mean k {mean_k:5.1f} N/m")
    print(", ".join(f"{n} {name}" for name, n in counts.most_common()))


if __name__ == "__main__":
    main()
