"""An env's throughput against its physics limit, the same method for every task.

The env is the one users get from ``gymnasium.make`` (its wrappers included: TimeLimit,
OrderEnforcing, PassiveEnvChecker). A fixed sequence of random actions is played once untimed, the
integration state at the start of every step's physics recorded (with the model parameters a reset
may change). The physics limit is ``mj_step(nstep=n)`` from each recorded state (restored with
``mj_setState``, controls held) on a second instance of the env's model: the same contacts, no controller, no
Python env. The sequence is then played again from the same seed, timed in chunks of one episode,
and each chunk's physics is timed right after it, so that both figures of a pair see the same load;
the result is the median over the pairs (a shared machine's load moves faster than a whole run).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class _RecordingSimulation:
    """Stands in for an env's C++ simulation loop: records the state at the start of each step()."""

    def __init__(self, simulation: Any, record: Callable[[], None]) -> None:
        self._simulation, self._record = simulation, record

    def step(self, *args: Any) -> Any:
        self._record()
        return self._simulation.step(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._simulation, name)


def visited_states(env: Any, actions: list[np.ndarray], seed: int,
                   model_parameters: Callable[[], Any] = lambda: None) -> list[tuple[np.ndarray, Any]]:
    """(integration state, model parameters) of each step of ``actions`` from reset(seed), taken
    where the physics starts: inside an env with a C++ loop (``.simulation``) just before it runs
    (set-point, mocap and kicks applied), else before ``env.step``."""
    u = env.unwrapped
    model, data = u.model, u.data
    states: list[tuple[np.ndarray, Any]] = []

    def record() -> None:
        state = np.empty(mujoco.mj_stateSize(model, SPEC))
        mujoco.mj_getState(model, data, state, SPEC)
        states.append((state, model_parameters()))

    simulation = getattr(u, "simulation", None)
    if simulation is not None:
        u.simulation = _RecordingSimulation(simulation, record)
    env.reset(seed=seed)
    try:
        for action in actions:
            if simulation is None:
                record()
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    finally:
        if simulation is not None:
            u.simulation = simulation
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


def paired_rates(env: Any, physics_env: Any, actions: list[np.ndarray], seed: int, nstep: int,
                 states: list[tuple[np.ndarray, Any]], chunk: int,
                 apply_parameters: Callable[[Any], None] = lambda p: None) -> list[tuple[float, float]]:
    """(env steps/s, physics steps/s) for each chunk of ``actions``, timed back to back."""
    pairs = []
    env.reset(seed=seed)
    for start in range(0, len(actions), chunk):
        begin = time.perf_counter()
        for action in actions[start:start + chunk]:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        env_rate = min(chunk, len(actions) - start) / (time.perf_counter() - begin)
        pairs.append((env_rate, physics_rate(physics_env, states[start:start + chunk], nstep,
                                             apply_parameters)))
    return pairs


def print_pairs(pairs: dict[str, list[tuple[float, float]]], target: float) -> None:
    """Per figure: median env and physics steps/s and the median ratio of the pairs."""
    print(f"{'figure':<8}{'env steps/s':>13}{'physics steps/s':>17}{'ratio':>8}{'pairs':>7}")
    for name, rows in pairs.items():
        env_rates, physics_rates = np.array(rows).T
        ratio = float(np.median(env_rates / physics_rates))
        print(f"{name:<8}{np.median(env_rates):>13.0f}{np.median(physics_rates):>17.0f}"
              f"{ratio:>8.2f}{len(rows):>7}")
    print(f"target: env / physics >= {target} (median over pairs)")


class _TimedSimulation:
    """Stands in for an env's C++ simulation loop: sums the thread CPU time of its step() calls."""

    def __init__(self, simulation: Any) -> None:
        self._simulation, self.ns = simulation, 0

    def step(self, *args: Any) -> Any:
        start = time.thread_time_ns()
        result = self._simulation.step(*args)
        self.ns += time.thread_time_ns() - start
        return result

    def __getattr__(self, name: str) -> Any:
        return getattr(self._simulation, name)


def cost_breakdown(env: Any, physics_env: Any, actions: list[np.ndarray], seed: int, nstep: int,
                   states: list[tuple[np.ndarray, Any]], chunk: int) -> list[dict[str, float]]:
    """Thread CPU microseconds per step (other processes' time does not count; their cache and
    core sharing does) of an env with a C++ loop (``.simulation``), for each chunk of ``actions``
    timed back to back as in ``paired_rates``: ``env``, the whole env.step (resets included);
    ``loop``, the loop's step() inside it (the physics, the controller's cycles, the kinematics
    after them); ``physics``, mj_step(nstep) from the chunk's visited states."""
    u = env.unwrapped
    timed = _TimedSimulation(u.simulation)
    model, data = physics_env.unwrapped.model, physics_env.unwrapped.data
    rows = []
    u.simulation = timed
    try:
        env.reset(seed=seed)
        for first in range(0, len(actions), chunk):
            timed.ns, begin = 0, time.thread_time_ns()
            for action in actions[first:first + chunk]:
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            env_ns, loop_ns, begin = time.thread_time_ns() - begin, timed.ns, time.thread_time_ns()
            for state, _ in states[first:first + chunk]:
                mujoco.mj_setState(model, data, state, SPEC)
                mujoco.mj_step(model, data, nstep=nstep)
            physics_ns = time.thread_time_ns() - begin
            per_step = 1e-3 / min(chunk, len(actions) - first)
            rows.append({"physics": physics_ns * per_step, "loop": loop_ns * per_step,
                         "env": env_ns * per_step})
    finally:
        u.simulation = timed._simulation
    return rows


def print_breakdown(rows: list[dict[str, float]]) -> None:
    """Medians over the chunks: the physics, the C++ loop beyond it, the Python env beyond that."""
    def median(f: Callable[[dict[str, float]], float]) -> float:
        return float(np.median([f(row) for row in rows]))

    print(f"thread CPU time per step, median of {len(rows)} chunks:")
    print(f"  physics (mj_step)     {median(lambda r: r['physics']):7.1f} us")
    print(f"  C++ loop - physics    {median(lambda r: r['loop'] - r['physics']):7.1f} us")
    print(f"  Python env - C++ loop {median(lambda r: r['env'] - r['loop']):7.1f} us")
    print(f"  physics / env         {median(lambda r: r['physics'] / r['env']):7.3f}")


def random_actions(env: Any, steps: int, seed: int) -> list[np.ndarray]:
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(steps)]
