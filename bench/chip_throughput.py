"""Throughput of scape/Chip-v0 against its physics limit, measured in the same run.

    python bench/chip_throughput.py [--steps 2000] [--repeats 3]

Figures, in policy steps per second (one step = 0.04 s = 20 physics steps):
  physics     mujoco.mj_step(model, data, nstep=20) on the Chip model from the states the env
              visits (same contacts), targets held: no controller, no Python env;
  env         gymnasium.make("scape/Chip-v0"), the scripted push with random stiffness actions
              (the fingertip on the chip most of the time), uncertainties on, resets included; the
              C++ loop runs the stiffness controller at each of the 20 physics steps.
Target: env / physics >= 0.9.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import scape  # noqa: F401
from scape.tasks.chip.demos import ChipDemoScript


class Driver:
    """The scripted push (restarted at every reset) plus random stiffness actions."""

    def __init__(self, env: gym.Env, seed: int) -> None:
        self.env, self.rng, self.script = env, np.random.default_rng(seed), ChipDemoScript()

    def reset(self, seed: int | None = None):
        self.act = self.script.start()
        self.obs, self.info = self.env.reset(seed=seed)

    def step(self) -> None:
        action = np.append(self.act(self.obs, self.info), self.rng.uniform(-1, 1, size=2))
        self.obs, _, terminated, truncated, self.info = self.env.step(action)
        if terminated or truncated:
            self.reset()


def run_env(env: gym.Env, steps: int) -> tuple[float, list[np.ndarray]]:
    """Steps/s, and the integration states visited (recorded in an untimed pass first)."""
    model, data = env.unwrapped.model, env.unwrapped.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    driver = Driver(env, 0)
    driver.reset(seed=0)
    states = []
    for _ in range(steps):
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        states.append(state)
        driver.step()
    driver = Driver(env, 0)
    driver.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        driver.step()
    return steps / (time.perf_counter() - start), states


def physics_rate(env: gym.Env, states: list[np.ndarray], nstep: int = 20) -> float:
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
    if args.steps < 1 or args.repeats < 1:
        parser.error("--steps and --repeats must be at least 1")
    env = gym.make("scape/Chip-v0")
    best = dict.fromkeys(("physics", "env"), 0.0)
    for _ in range(args.repeats):  # interleaved, so that load changes hit both figures alike
        rate, states = run_env(env, args.steps)
        best["env"] = max(best["env"], rate)
        best["physics"] = max(best["physics"], physics_rate(env, states))
    print(f"{'figure':<12}{'steps/s':>10}{'ratio':>8}")
    for name in ("physics", "env"):
        print(f"{name:<12}{best[name]:>10.0f}{best[name] / best['physics']:>8.2f}")
    print(f"env / physics = {best['env'] / best['physics']:.2f} (target 0.9)")


if __name__ == "__main__":
    main()
