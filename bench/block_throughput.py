"""Throughput of scape/Block-v0 against its physics limit and against gymnasium-robotics' own
Fetch pick-and-place env, measured in the same run.

    python bench/block_throughput.py [--steps 2000] [--repeats 3]

The method is bench/physics_limit.py's (the env as gymnasium.make returns it, wrappers included).
Figures, in policy steps per second (one step = 0.04 s = 20 physics steps):
  physics     mujoco.mj_step(model, data, nstep=20) on the Block model from the states the env
              visits (same contacts), targets held: no controller, no Python env;
  env         gymnasium.make("scape/Block-v0"), random actions, uncertainties on, resets included;
              the C++ loop runs the stiffness controller at each of the 20 physics steps;
  fetch       gymnasium-robotics' FetchPickAndPlace-v4, random actions, resets included;
  fetch-phys  mj_step(nstep=20) on the Fetch model from the states that env visits.
Targets: env / physics >= 0.9; fetch / fetch-phys is printed beside it.
"""
from __future__ import annotations

import argparse

import gymnasium as gym

import scape  # noqa: F401
from physics_limit import physics_rate, play, print_ratios, random_actions, visited_states

PHYSICS_STEPS = {"env": 20, "fetch": 20}   # mj_step per policy step: Block and Fetch both 0.04 s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs per figure")
    args = parser.parse_args()
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    envs = {"env": gym.make("scape/Block-v0"), "fetch": gym.make("FetchPickAndPlace-v4")}
    actions = {name: random_actions(env, args.steps, seed=0) for name, env in envs.items()}
    states = {name: visited_states(env, actions[name], seed=0) for name, env in envs.items()}
    best = dict.fromkeys(("physics", "env", "fetch-phys", "fetch"), 0.0)
    for _ in range(args.repeats):  # interleaved, so that load changes hit all figures alike
        for name, env in envs.items():
            limit = "physics" if name == "env" else "fetch-phys"
            best[name] = max(best[name], play(env, actions[name], seed=0))
            best[limit] = max(best[limit], physics_rate(env, states[name], PHYSICS_STEPS[name]))
    print_ratios(best, {"physics": "physics", "env": "physics", "fetch-phys": "fetch-phys",
                        "fetch": "fetch-phys"}, target=0.9)


if __name__ == "__main__":
    main()
