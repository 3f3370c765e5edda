"""Throughput of scape/Chip-v0 against its physics limit, measured in the same run.

    python bench/chip_throughput.py [--steps 2000] [--repeats 3]

The method is bench/physics_limit.py's: the env as gymnasium.make returns it (wrappers included),
uncertainties on, resets included, timed an episode (50 steps) at a time, each episode paired with
mujoco.mj_step(model, data, nstep=20) from the states it visited (same contacts, targets held: no
controller, no Python env). The actions are those of the scripted push with random stiffness
actions (the fingertip on the chip most of the time), recorded once and then replayed from the same
seed. The C++ loop runs the stiffness controller at each of the 20 physics steps.
Target: env / physics >= 0.9.

--breakdown adds where a step's time goes, in thread CPU time (physics_limit.cost_breakdown):
the physics alone, the C++ loop around it, the Python env around that.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import scape  # noqa: F401
from physics_limit import (cost_breakdown, paired_rates, print_breakdown, print_pairs,
                           visited_states)
from scape.tasks.chip.demos import ChipDemoScript

PHYSICS_STEPS = 20   # mj_step per policy step (0.04 s)
EPISODE = 50         # steps


def scripted_actions(env: gym.Env, steps: int, seed: int) -> list[np.ndarray]:
    """The scripted push (restarted at every reset) plus random stiffness actions, from reset(seed)."""
    rng, script = np.random.default_rng(seed), ChipDemoScript()
    act = script.start()
    obs, info = env.reset(seed=seed)
    actions = []
    for _ in range(steps):
        action = np.append(act(obs, info), rng.uniform(-1, 1, size=2)).astype(np.float32)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            act = script.start()
            obs, info = env.reset()
    return actions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3, help="plays of the action sequence")
    parser.add_argument("--breakdown", action="store_true",
                        help="also the thread CPU time of the physics, the C++ loop and the Python env")
    args = parser.parse_args()
    if args.steps < 1 or args.repeats < 1:
        parser.error("--steps and --repeats must be at least 1")
    env, physics_env = gym.make("scape/Chip-v0"), gym.make("scape/Chip-v0")
    actions = scripted_actions(env, args.steps, seed=0)
    states = visited_states(env, actions, seed=0)
    pairs: list[tuple[float, float]] = []
    for _ in range(args.repeats):
        pairs += paired_rates(env, physics_env, actions, 0, PHYSICS_STEPS, states, EPISODE)
    print_pairs({"env": pairs}, target=0.9)
    if args.breakdown:
        print_breakdown([row for _ in range(args.repeats) for row in
                         cost_breakdown(env, physics_env, actions, 0, PHYSICS_STEPS, states, EPISODE)])


if __name__ == "__main__":
    main()
