"""Throughput of scape/Block-v0 against its physics limit and against gymnasium-robotics' own
Fetch pick-and-place env, measured in the same run.

    python bench/block_throughput.py [--steps 1000] [--repeats 3]

The method is bench/physics_limit.py's: the env as gymnasium.make returns it (wrappers included),
random actions, uncertainties on, resets included, timed an episode (50 steps) at a time, each
episode paired with mujoco.mj_step(model, data, nstep=20) from the states it visited (same
contacts, targets held: no controller, no Python env). Steps per second (one step = 0.04 s = 20
physics steps) and the median ratio over the pairs, for
  env    scape/Block-v0: the C++ loop runs the stiffness controller at each of the 20 physics steps;
  fetch  gymnasium-robotics' FetchPickAndPlace-v4, for comparison.
Target: env / physics >= 0.9.
"""
from __future__ import annotations

import argparse

import gymnasium as gym

import scape  # noqa: F401
from physics_limit import paired_rates, print_pairs, random_actions, visited_states

IDS = {"env": "scape/Block-v0", "fetch": "FetchPickAndPlace-v4"}
PHYSICS_STEPS = 20   # mj_step per policy step: Block and Fetch both 0.04 s
EPISODE = 50         # steps, both


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3, help="plays of the action sequence")
    args = parser.parse_args()
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    pairs: dict[str, list[tuple[float, float]]] = {name: [] for name in IDS}
    runs = {}
    for name, gym_id in IDS.items():
        env, physics_env = gym.make(gym_id), gym.make(gym_id)
        actions = random_actions(env, args.steps, seed=0)
        runs[name] = (env, physics_env, actions, visited_states(env, actions, seed=0))
    for _ in range(args.repeats):  # interleaved, so that load changes hit both envs alike
        for name, (env, physics_env, actions, states) in runs.items():
            pairs[name] += paired_rates(env, physics_env, actions, 0, PHYSICS_STEPS, states, EPISODE)
    print_pairs(pairs, target=0.9)


if __name__ == "__main__":
    main()
