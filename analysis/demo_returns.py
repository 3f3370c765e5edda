"""What the demonstrations are worth under the task's reward, against staying where the episode
started: the comparison the Q-filter makes, Q(s, a_demo) > Q(s, pi(s)), at the first state.

    python analysis/demo_returns.py DEMOS.npz [--env chip]

Per demonstration: its return (the rewards stored with it, the env's own), the first step whose
task reward is 0 (-1 if none), the safety part of the return (the sum of what the force or motion
penalty took), and the return of an episode that keeps the object where it started (its initial
achieved goal held for all T steps, no force: the env's ``compute_reward``). Summary: how many
demonstrations beat staying away. The returns are those of the recorded goal, before HER.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", help="a demonstration file of scape-demos or scape-train")
    parser.add_argument("--env", default="chip", help="the task the file belongs to (default chip)")
    args = parser.parse_args()

    import scape  # noqa: F401  (registers the envs)
    from scape.demos.schema import load_demos
    from scape.tasks import UnknownTaskError, get_task

    try:
        demos = load_demos(args.demos)
        task = get_task(args.env)
    except (ValueError, UnknownTaskError) as error:
        print(f"demo_returns: error: {error}", file=sys.stderr)
        return 2
    meta = demos.metadata
    env = task.make(meta.get("control", "position"), False, **(meta.get("env_kwargs") or {}))
    reward = env.unwrapped.compute_reward
    rewards = np.asarray(demos.rewards, np.float64)
    n, T = rewards.shape
    if demos.desired_goal.shape[-1] != env.observation_space["desired_goal"].shape[-1]:
        print(f"demo_returns: error: {args.demos} does not have the goal layout of {args.env} "
              f"with {meta.get('env_kwargs') or 'its default options'}", file=sys.stderr)
        return 2

    if meta.get("env_version") != getattr(env.unwrapped, "env_version", None):
        print(f"demo_returns: error: {args.demos} was recorded with version "
              f"{meta.get('env_version')} of the env, this is version "
              f"{getattr(env.unwrapped, 'env_version', None)}; remake it", file=sys.stderr)
        return 2
    no_force = {key: np.zeros((T,) + np.shape(value)[2:], np.float64)
                for key, value in demos.info.items() if key not in ("is_safe", "is_success")}

    print(f"{n} demonstrations of {T} steps, {args.demos}")
    print(f"{'demo':>4} {'return':>8} {'first r_task=0':>15} {'safety part':>12} {'stay away':>10}")
    beats = 0
    for i in range(n):
        goal = demos.desired_goal[i, :T]
        # the task part: the same achieved goals without the penalty's force (for a layout with
        # the force inside the goal this still holds it; then the safety column reads 0)
        task = np.asarray(reward(demos.achieved_goal[i, 1:T + 1], goal, no_force), np.float64)
        stay = float(np.sum(reward(np.repeat(demos.achieved_goal[i, :1], T, axis=0), goal,
                                   no_force)))
        ret = float(rewards[i].sum())
        beats += ret > stay
        task_zero = np.flatnonzero(task > -0.5)
        first = int(task_zero[0]) if task_zero.size else -1
        print(f"{i:>4} {ret:>8.1f} {first:>15} {ret - task.sum():>12.1f} {stay:>10.1f}")
    returns = rewards.sum(axis=1)
    print(f"mean return {returns.mean():.1f} (min {returns.min():.1f}, max {returns.max():.1f}); "
          f"{beats} of {n} beat staying away")
    return 0


if __name__ == "__main__":
    sys.exit(main())
