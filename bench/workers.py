"""Env steps per second of N parallel exploration workers against one, measured in the same run.

    python bench/workers.py [--env nufingers] [--workers 2] [--episodes 20] [--repeats 3]

Each worker has its own env and generator and acts with the learner's numpy actor (3 x 256, the
exploration noise of training), as ``scape-train --workers N`` collects: ``workers.Workers`` runs
them on threads, one per CPU at most (the C++ control loop releases the GIL while it steps MuJoCo);
with more workers than CPUs also on one thread per worker, what that cap avoids. For comparison the
same episodes in N worker processes (a ``multiprocessing`` pool whose processes hold their env and
actor; the actor's weights are not sent per collection, so this is an upper bound for processes).
Figures are all workers' env steps per second of wall time, the best of ``--repeats`` interleaved
runs; the ratio is against one worker on the calling thread. The load average is printed beside
them: on a machine with fewer free cores than workers the ratio falls, and where the kernel groups
the scheduling by process group (``sched_autogroup``), every busy group gets an equal share of the CPUs,
so on a loaded machine the ratio measures that share, not the workers. A control figure says what
the machine gives N threads at the moment: ``hashlib`` digests of large buffers (pure C, GIL
released, perfectly parallel) on 1 and N threads; the workers' ratio over the control's is their
parallel efficiency. Also printed: the share of
a step that holds the GIL (all but the C++ ``simulation.step``, timed with one worker), which bounds
what threads can reach on idle cores: N workers at most min(N, 1 / share).
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import time

import numpy as np
import torch

_CHILD: dict = {}


def _make_env(name: str):
    from scape.tasks import get_task
    return get_task(name).make("stiffness", True)


def _make_agent(env):
    from scape.learner.ddpg_bc import AgentConfig, DDPGBC
    torch.manual_seed(0)
    o = env.observation_space
    return DDPGBC(AgentConfig(obs_dim=o["observation"].shape[-1], goal_dim=o["desired_goal"].shape[-1],
                              action_dim=env.action_space.shape[-1], T=_length(env)))


def _length(env) -> int:
    from scape.learner.trainer import _episode_length
    return _episode_length(env, "bench")


def _policy(agent):
    return lambda o, g, rng: agent.act(o, g, rng, 0.1, 0.1)


def thread_rate(name: str, n: int, episodes: int, seed: int, threads: int | None = None) -> float:
    """N workers on ``threads`` threads (None: ``scape-train``'s, one per CPU at most)."""
    from scape.learner.workers import Workers, worker_rngs
    envs = [_make_env(name) for _ in range(n)]
    agent, T = _make_agent(envs[0]), _length(envs[0])
    workers = Workers(envs, worker_rngs(seed, np.random.default_rng(seed), n), threads)
    workers.run(_policy(agent), T, None, 1)                        # warm-up
    t0 = time.perf_counter()
    workers.run(_policy(agent), T, None, episodes)
    rate = n * episodes * T / (time.perf_counter() - t0)
    workers.close()
    return rate


class _TimedSimulation:
    """The env's C++ simulation with the time spent in ``step`` (GIL released) added up."""

    def __init__(self, inner) -> None:
        self.inner, self.seconds = inner, 0.0

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def step(self, *args):
        t0 = time.perf_counter()
        result = self.inner.step(*args)
        self.seconds += time.perf_counter() - t0
        return result


def gil_share(name: str, episodes: int, seed: int) -> float:
    """Fraction of one worker's collection time spent outside the C++ step."""
    from scape.learner.rollout import run_episode
    env = _make_env(name)
    agent, T = _make_agent(env), _length(env)
    timed = env.unwrapped.simulation = _TimedSimulation(env.unwrapped.simulation)
    rng = np.random.default_rng(seed)
    policy = _policy(agent)
    t0 = time.perf_counter()
    for i in range(episodes):
        run_episode(env, lambda o, g: policy(o, g, rng), T, seed + i)
    total = time.perf_counter() - t0
    env.close()
    return 1.0 - timed.seconds / total


def _child_init(name: str) -> None:
    torch.set_num_threads(1)
    env = _make_env(name)
    _CHILD.update(env=env, agent=_make_agent(env), T=_length(env))


def _child_episodes(args: tuple[int, int]) -> list:
    from scape.learner.rollout import run_episode
    episodes, seed = args
    rng = np.random.default_rng(seed)
    policy = _policy(_CHILD["agent"])
    return [run_episode(_CHILD["env"], lambda o, g: policy(o, g, rng), _CHILD["T"],
                        int(rng.integers(0, 2**31 - 1)))[0] for _ in range(episodes)]


def process_rate(name: str, n: int, episodes: int, seed: int) -> float:
    with multiprocessing.get_context("fork").Pool(n, _child_init, (name,)) as pool:
        pool.map(_child_episodes, [(1, seed + i) for i in range(n)])  # warm-up
        t0 = time.perf_counter()
        results = pool.map(_child_episodes, [(episodes, seed + i) for i in range(n)])
        dt = time.perf_counter() - t0
    steps = sum(len(ep["action"]) for worker in results for ep in worker)
    return steps / dt


def control_rate(n: int, rounds: int = 40) -> float:
    """Digests per second of 4 MB buffers on n threads: what the machine gives n threads now."""
    import hashlib
    from concurrent.futures import ThreadPoolExecutor
    data = bytes(4 << 20)

    def digests(_: int) -> None:
        for _ in range(rounds):
            hashlib.sha256(data).digest()

    with ThreadPoolExecutor(n) as pool:
        t0 = time.perf_counter()
        list(pool.map(digests, range(n)))
        return n * rounds / (time.perf_counter() - t0)


def _autogroup() -> bool:
    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled") as f:
            return f.read().strip() == "1"
    except OSError:
        return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="nufingers")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=20, help="per worker and run")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from scape.learner.workers import default_threads
    threads = default_threads(args.workers)
    figures = {"1 worker": lambda r: thread_rate(args.env, 1, args.episodes, r),
               f"{args.workers} workers, threads":
                   lambda r: thread_rate(args.env, args.workers, args.episodes, r)}
    if threads < args.workers:   # what the cap on threads avoids
        figures[f"{args.workers} workers, {args.workers} threads"] = \
            lambda r: thread_rate(args.env, args.workers, args.episodes, r, args.workers)
    figures.update({
               f"{args.workers} workers, processes":
                   lambda r: process_rate(args.env, args.workers, args.episodes, r),
               "control, 1 thread": lambda r: control_rate(1),
               f"control, {args.workers} threads": lambda r: control_rate(args.workers)})
    best = {name: 0.0 for name in figures}
    load, shares = [os.getloadavg()[0]], []
    for r in range(args.repeats):        # interleaved, so drifting machine load hits all alike
        for name, measure in figures.items():
            best[name] = max(best[name], measure(r))
        shares.append(gil_share(args.env, args.episodes, r))
        load.append(os.getloadavg()[0])
    print(f"env {args.env}, {os.cpu_count()} CPUs, 1-min load average during the runs "
          f"{min(load):.1f}-{max(load):.1f}")
    control = best[f"control, {args.workers} threads"] / best["control, 1 thread"]
    print(f"'threads': the {threads} thread(s) of scape-train --workers {args.workers} here")
    print(f"{'figure':<28}{'env steps/s':>12}{'ratio':>8}")
    for name, rate in best.items():
        if not name.startswith("control"):
            print(f"{name:<28}{rate:>12.0f}{rate / best['1 worker']:>8.2f}")
    threads = best[f"{args.workers} workers, threads"] / best["1 worker"]
    print(f"control: {args.workers} GIL-free threads get {control:.2f}x of one now; the threaded "
          f"workers' parallel efficiency {threads / control:.2f}")
    if _autogroup() and max(load) > os.cpu_count():
        print("note: sched_autogroup is on and the load exceeds the CPUs: this process group gets a "
              "fixed share of them, which caps the ratio whatever the workers do")
    share = float(np.median(shares))
    print(f"GIL-held share of a step {share:.2f} (median of {len(shares)}): {args.workers} threads "
          f"reach at most {min(args.workers, 1.0 / share):.2f}x on idle cores")


if __name__ == "__main__":
    main()
