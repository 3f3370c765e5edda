"""Throughput of scape/Block-v0 against its physics limit and against gymnasium-robotics' own
Fetch pick-and-place env, measured in the same run.

    python bench/block_throughput.py [--steps 2000] [--repeats 3]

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
import time

import gymnasium as gym
import mujoco
import numpy as np

import scape  # noqa: F401


def run_env(env, steps: int) -> tuple[float, list[np.ndarray]]:
    """Steps/s of random actions, and the integration states visited (recorded untimed first)."""
    model, data = env.unwrapped.model, env.unwrapped.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    env.action_space.seed(0)
    env.reset(seed=0)
    states = []
    for _ in range(steps):
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        states.append(state)
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start), states


def physics_rate(env, states: list[np.ndarray], nstep: int = 20) -> float:
    model, data = env.unwrapped.model, env.unwrapped.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    start = time.perf_counter()
    for state in states:
        mujoco.mj_setState(model, data, state, spec)
        mujoco.mj_step(model, data, nstep=nstep)
    return len(states) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs per figure")
    args = parser.parse_args()
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    block, fetch = gym.make("scape/Block-v0"), gym.make("FetchPickAndPlace-v4")
    best = dict.fromkeys(("physics", "env", "fetch-phys", "fetch"), 0.0)
    for _ in range(args.repeats):  # interleaved, so that load changes hit all figures alike
        rate, states = run_env(block, args.steps)
        best["env"] = max(best["env"], rate)
        best["physics"] = max(best["physics"], physics_rate(block, states))
        rate, states = run_env(fetch, args.steps)
        best["fetch"] = max(best["fetch"], rate)
        best["fetch-phys"] = max(best["fetch-phys"], physics_rate(fetch, states))
    print(f"{'figure':<12}{'steps/s':>10}{'ratio':>8}")
    for name, limit in (("physics", "physics"), ("env", "physics"), ("fetch-phys", "fetch-phys"),
                        ("fetch", "fetch-phys")):
        print(f"{name:<12}{best[name]:>10.0f}{best[name] / best[limit]:>8.2f}")
    print(f"env / physics = {best['env'] / best['physics']:.2f} (target 0.9); "
          f"fetch / its physics = {best['fetch'] / best['fetch-phys']:.2f}")


if __name__ == "__main__":
    main()
