"""Throughput of scape/NuFingers-v0 against the physics limit, measured in the same run.

    python bench/env_throughput.py [--steps 1500] [--repeats 3]

The method is bench/physics_limit.py's: the env as gymnasium.make returns it (wrappers included),
random actions, uncertainties on, resets included, timed an episode (75 steps) at a time, each
episode paired with mujoco.mj_step(model, data, nstep=100) from the states it visited (same
contacts and object parameters, motor targets held: no controller, no Python env). Steps per
second (one step = 0.2 s = 100 physics steps) and the median ratio over the pairs, for
  env     scape/NuFingers-v0: the C++ loop runs the stiffness controller at every physics step;
  env-py  the same env with the controller called from Python at every physics step
          (controller.update + mujoco.mj_step(model, data) in a Python loop).
The target is env / physics >= 0.9.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import mujoco
import numpy as np

import scape  # noqa: F401
from physics_limit import paired_rates, print_pairs, random_actions, visited_states

EPISODE = 75   # steps


class PythonLoopSimulation:
    """Drop-in for scape._core.NuFingersSimulation that runs the same cycle from Python."""

    def __init__(self, env) -> None:
        self.env = env
        self.model, self.data, self.controller = env.model, env.data, env.controller
        self.rm = env.motor_pulley_radius
        self.alpha = 1.0 - np.exp(-self.model.opt.timestep / env.controller_config.force_filter_tau)
        self.sensor = self.model.sensor("object_touch").adr[0]
        self.force_true = self.force_true_peak = 0.0

    def reset_force_filter(self, value: float = 0.0) -> None:
        self.force_true = self.force_true_peak = value

    def reset_stats(self) -> None:
        pass

    def step(self, x_d, k, k_lim, n_cycles: int) -> int:
        m, d, c, env = self.model, self.data, self.controller, self.env
        c.set_setpoint(x_d, k, k_lim)
        self.force_true_peak = self.force_true
        for _ in range(n_cycles):
            q = d.qpos[env._finger_qpos]
            cmd = c.update(q, np.clip(d.ctrl[env._actuators], -3.0, 3.0) * self.rm)
            d.ctrl[env._actuators] = np.clip(cmd / self.rm, -3.0, 3.0)
            mujoco.mj_step(m, d)
            self.force_true += self.alpha * (d.sensordata[self.sensor] - self.force_true)
            self.force_true_peak = max(self.force_true_peak, self.force_true)
        mujoco.mj_forward(m, d)
        return n_cycles


def nufingers(python_loop: bool = False):
    env = gym.make("scape/NuFingers-v0", uncertainties=True)
    if python_loop:
        env.unwrapped.simulation = PythonLoopSimulation(env.unwrapped)
    return env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3, help="plays of the action sequence")
    args = parser.parse_args()
    envs = {"env": nufingers(), "env-py": nufingers(python_loop=True)}
    physics_env = nufingers()
    u, editor = envs["env"].unwrapped, physics_env.unwrapped._editor
    actions = random_actions(envs["env"], args.steps, seed=0)
    states = visited_states(envs["env"], actions, seed=0, model_parameters=lambda: u.object_parameters)
    short = max(args.steps // 10, EPISODE)   # the Python loop is slow: its first episodes only
    pairs: dict[str, list[tuple[float, float]]] = {name: [] for name in envs}
    for _ in range(args.repeats):  # interleaved, so that load changes hit both alike
        for name, env in envs.items():
            n = args.steps if name == "env" else short
            pairs[name] += paired_rates(env, physics_env, actions[:n], 0, u.n_control_cycles,
                                        states[:n], EPISODE, editor.apply)
    print_pairs(pairs, target=0.9)


if __name__ == "__main__":
    main()
