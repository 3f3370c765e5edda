"""Exploration workers: N envs, each with its own seed stream, stepped in parallel on threads.

The authors ran 8 MPI workers (``train_exp.py``), each with its own env, seeded seed + 1e6 x rank.
Here one process holds N envs and N numpy generators (worker 0 uses the trainer's, seeded ``seed``,
so one worker is the single-process run; worker i > 0 is seeded ``seed + 1_000_000 * i``). The workers
run on a pool of threads, one per core at most (``default_threads``): the C++ control loop that
steps MuJoCo releases the GIL, so the envs' physics runs on all cores while the Python around it
(the env wrapper, the numpy actor) takes turns. More threads than cores only add contention for
the GIL (on the quiet 2-core machine 8 workers made 1.38x the env steps/s of one worker on 8
threads, 1.72x on 2; ``bench/workers.py --workers 8``), so a thread runs its workers one after
another. Each worker's episodes depend only on its own env, its own generator and the policy,
which does not change during a collection, so the result depends neither on the threads' timing
nor on their number.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

from scape.learner.rollout import run_episode

# policy(observation, desired_goal, worker_rng) -> action
WorkerPolicy = Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]

WORKER_SEED_STRIDE = 1_000_000


def worker_rngs(seed: int, rng0: np.random.Generator, n: int) -> list[np.random.Generator]:
    """Worker 0's generator is ``rng0``; worker i's is seeded seed + 1e6 x i (the authors' rule)."""
    return [rng0] + [np.random.default_rng(seed + WORKER_SEED_STRIDE * i) for i in range(1, n)]


def default_threads(workers: int) -> int:
    """Threads for ``workers`` workers: one per worker, at most one per CPU of this process."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(workers, cpus or 1))


class Workers:
    def __init__(self, envs: list, rngs: list[np.random.Generator], threads: int | None = None):
        if len(envs) != len(rngs) or not envs:
            raise ValueError("one generator per env, at least one env")
        self.envs, self.rngs = envs, rngs
        self.threads = default_threads(len(envs)) if threads is None else max(1, min(threads, len(envs)))
        self._pool = ThreadPoolExecutor(self.threads, "scape-worker") if self.threads > 1 else None

    def __len__(self) -> int:
        return len(self.envs)

    def _episodes(self, i: int, policy: WorkerPolicy, T: int, keys: dict | None, n: int) -> list:
        env, rng = self.envs[i], self.rngs[i]
        out = []
        for _ in range(n):
            seed = int(rng.integers(0, 2**31 - 1))
            out.append(run_episode(env, lambda o, g: policy(o, g, rng), T, seed, keys))
        return out

    def run(self, policy: WorkerPolicy, T: int, keys: dict | None,
            n: int = 1) -> list[tuple[dict, dict]]:
        """``n`` episodes on every worker: [(episode, metrics)], worker 0's first."""
        if self._pool is None:
            return [result for i in range(len(self.envs))
                    for result in self._episodes(i, policy, T, keys, n)]
        futures = [self._pool.submit(self._episodes, i, policy, T, keys, n)
                   for i in range(len(self.envs))]
        return [result for future in futures for result in future.result()]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
        for env in self.envs:
            env.close()
