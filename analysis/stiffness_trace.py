"""k / k_max and a_k along evaluation episodes of a trained stiffness-control policy.

    python analysis/stiffness_trace.py POLICY.pt [--episodes 6] [--every 3]

The episodes of ``scape-eval`` (uncertainties on, seeds from 10000), printed every ``--every``
steps with whether the episode ended at the goal and intact: where a run's evaluation fails,
this shows whether the stiffness drifts (small a_k summed over the episode) or is driven down
(a_k at -1 for several steps).
"""
from __future__ import annotations

import argparse
import sys

from trained_policy import EVAL_SEED, PolicyEnvError, policy_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--every", type=int, default=3)
    args = parser.parse_args()
    import torch

    task = __import__("json").loads(torch.jit.load(args.policy).metadata_json)["env"]
    try:
        env, act, meta = policy_env(args.policy, task)
    except PolicyEnvError as error:
        sys.exit(f"stiffness_trace: {error}")
    if meta["control"] != "stiffness":
        sys.exit("stiffness_trace: a position-control policy has no stiffness to trace")
    T = int(env.spec.max_episode_steps)
    for episode in range(args.episodes):
        obs, info = env.reset(seed=EVAL_SEED + episode)
        k, a_k, intact = [], [], True
        for _ in range(T):
            action = act(obs)
            obs, _, _, _, info = env.step(action)
            k.append(info["k"] / info["k_max"])
            a_k.append(float(action[-2]))
            intact &= bool(info["is_safe"])
        ok = bool(info["is_success"]) and intact
        print(f"episode {episode}: {'success' if ok else 'failure'}"
              f"{'' if intact else ' (broken)'}")
        print("  k/k_max " + " ".join(f"{v:5.2f}" for v in k[::args.every]))
        print("  a_k     " + " ".join(f"{v:+5.2f}" for v in a_k[::args.every]))


if __name__ == "__main__":
    main()
