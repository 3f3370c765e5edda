"""The held stiffness of the demonstrations, found by trying the script on the ladder (the default).

A fragile task's demonstrations need a stiffness at which the object survives, and that value is
what SCAPE exists to learn: the toolkit never asks the user for it, nor does a task folder hold
one. This rule finds it from the script and the env alone: the task's scripted position-control
demonstrator is played in stiffness control at each rung of the stiffness ladder
(:func:`scape.demos.stiffness_ladder.stiffness_ladder`: the same rungs in units of k_max for every
task), from the stiffest down, for the n episodes the run will clone; the first rung at which every
episode is safe at every step (the env's own ``is_safe``) is the demonstrations' held stiffness.
Every rung tried is kept in the file's metadata (``stiffness_search``), with its safe and
successful episodes. The learner starts from that stiffness and changes it where its critic finds
better (docs/learner.md).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from scape.demos.schema import DemoSet
from scape.demos.stiffness_ladder import DEFAULT_RUNGS, stiffness_ladder

FOUND = "found"   # the held stiffness of demonstrations made by this rule (--demo-stiffness found)

Recorder = Callable[[float], DemoSet]   # held stiffness -> every episode tried, failures included


def episode_outcomes(demos: DemoSet) -> tuple[np.ndarray, np.ndarray]:
    """(safe at every step, ended at the goal) per episode of ``demos``."""
    safe = np.asarray(demos.info["is_safe"]).reshape(len(demos), -1).astype(bool).all(axis=1)
    success = np.asarray(demos.info["is_success"]).reshape(len(demos), -1)[:, -1].astype(bool)
    return safe, success


def find_held_stiffness(record: Recorder, floor: float,
                        rungs: int = DEFAULT_RUNGS) -> tuple[float, list[dict]]:
    """The stiffest rung of the ladder from 1 down to ``floor`` at which every episode that
    ``record(k)`` plays is safe, and the rungs tried (stiffness, episodes, safe, successes).
    ValueError when no rung keeps every episode safe."""
    tried = []
    for stiffness in stiffness_ladder(floor, rungs):
        safe, success = episode_outcomes(record(stiffness))
        tried.append({"stiffness": stiffness, "episodes": int(safe.size),
                      "safe": int(safe.sum()), "successes": int(success.sum())})
        if safe.all():
            return stiffness, tried
    outcome = ", ".join(f"{t['safe']}/{t['episodes']} at {t['stiffness']:.3g}" for t in tried)
    raise ValueError(f"no held stiffness of the ladder keeps every scripted episode safe "
                     f"(safe episodes: {outcome} k_max)")
