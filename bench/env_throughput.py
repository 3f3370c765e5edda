"""Throughput of scape/NuFingers-v0 against the physics limit, measured in the same run.

    python bench/env_throughput.py [--steps 3000] [--repeats 3]

The method is bench/physics_limit.py's (the env as gymnasium.make returns it, wrappers included).
Three figures, each in policy steps per second (one step = 0.2 s = 100 physics steps):
  physics   mujoco.mj_step(model, data, nstep=100) on the same model, no controller, no Python env,
            from the states the env visits (so the contacts are the same), motor targets held;
  env       gymnasium.make("scape/NuFingers-v0"), random actions, uncertainties on, resets included;
            the C++ loop runs the stiffness controller at every physics step;
  env-py    the same env, but the controller is called from Python at every physics step
            (controller.update + mujoco.mj_step(model, data) in a Python loop).
The target is env / physics >= 0.9.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import mujoco
import numpy as np

import scape  # noqa: F401
from physics_limit import physics_rate, play, print_ratios, random_actions, visited_states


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
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs per figure")
    args = parser.parse_args()
    env, env_py = nufingers(), nufingers(python_loop=True)
    u = env.unwrapped
    actions = random_actions(env, args.steps, seed=0)
    py_actions = actions[:max(args.steps // 10, 50)]
    states = visited_states(env, actions, seed=0, model_parameters=lambda: u.object_parameters)
    best = {"physics": 0.0, "env": 0.0, "env-py": 0.0}
    for _ in range(args.repeats):  # interleaved, so that load changes hit all figures alike
        best["physics"] = max(best["physics"], physics_rate(env, states, u.n_control_cycles,
                                                            u._editor.apply))
        best["env"] = max(best["env"], play(env, actions, seed=0))
        best["env-py"] = max(best["env-py"], play(env_py, py_actions, seed=0))
    print_ratios(best, dict.fromkeys(best, "physics"), target=0.9)


if __name__ == "__main__":
    main()
