"""An env's throughput against its physics limit, the same method for every task.

The env is the one users get from ``gymnasium.make`` (its wrappers included: TimeLimit,
OrderEnforcing, PassiveEnvChecker). A fixed sequence of random actions is played once untimed, the
integration state before every step recorded (with the model parameters a reset may change), then
played again from the same seed, timed, resets included. The physics limit is ``mj_step(nstep=n)``
from each recorded state (restored with ``mj_setState``, controls held): the same contacts, no
controller, no Python env. Best of several interleaved repeats, so that load changes hit the
figures alike.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


def play(env: Any, actions: list[np.ndarray], seed: int,
         on_step: Callable[[], None] | None = None) -> float:
    """Steps/s of ``actions`` from ``reset(seed)``, resets included; ``on_step`` before each step."""
    env.reset(seed=seed)
    start = time.perf_counter()
    for action in actions:
        if on_step is not None:
            on_step()
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def visited_states(env: Any, actions: list[np.ndarray], seed: int,
                   model_parameters: Callable[[], Any] = lambda: None) -> list[tuple[np.ndarray, Any]]:
    """(integration state, model parameters) before each step of ``play(env, actions, seed)``."""
    model, data = env.unwrapped.model, env.unwrapped.data
    states: list[tuple[np.ndarray, Any]] = []

    def record() -> None:
        state = np.empty(mujoco.mj_stateSize(model, SPEC))
        mujoco.mj_getState(model, data, state, SPEC)
        states.append((state, model_parameters()))

    play(env, actions, seed, on_step=record)
    return states


def physics_rate(env: Any, states: list[tuple[np.ndarray, Any]], nstep: int,
                 apply_parameters: Callable[[Any], None] = lambda p: None) -> float:
    """mj_step(nstep) per second from each recorded state (parameters applied where they change)."""
    model, data = env.unwrapped.model, env.unwrapped.data
    current = object()
    start = time.perf_counter()
    for state, parameters in states:
        if parameters is not current:
            apply_parameters(parameters)
            current = parameters
        mujoco.mj_setState(model, data, state, SPEC)
        mujoco.mj_step(model, data, nstep=nstep)
    return len(states) / (time.perf_counter() - start)


def random_actions(env: Any, steps: int, seed: int) -> list[np.ndarray]:
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(steps)]


def print_ratios(best: dict[str, float], limits: dict[str, str], target: float) -> None:
    """One line per figure: steps/s and the ratio to its limit (``limits[name]``)."""
    print(f"{'figure':<12}{'steps/s':>10}{'ratio':>8}")
    for name, limit in limits.items():
        print(f"{name:<12}{best[name]:>10.0f}{best[name] / best[limit]:>8.2f}")
    print(f"target: env / physics >= {target}")
