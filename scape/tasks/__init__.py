"""The tasks SCAPE knows: one folder each, one registration each.

A task is a robot, an environment and its scripted demonstrations. Its folder
(``scape/tasks/<name>/``) owns the env classes and their Gymnasium registration, the observation,
goal and action labels (attributes of the env), the scripted position-control demonstrations and
one :class:`Task` record that tells the learner, the CLIs and the export what they need. Nothing
outside the folder names the task. Adding a task is adding a folder that calls
:func:`register_task` and its name to ``TASK_PACKAGES`` below (docs/tasks.md).
"""
from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

# The task folders, imported (and so registered) by register_envs().
TASK_PACKAGES = ("nufingers", "block", "chip")
DEFAULT_TASK = "nufingers"   # what scape-train, scape-eval and scape-demos run without --env


class UnknownTaskError(ValueError):
    """A task name that no folder registered."""


@dataclass(frozen=True)
class Task:
    """What the learner and the CLIs know about a task.

    make(control, force_penalty=True, **env_kwargs) returns the TimeLimit-wrapped goal-conditioned
    env (control "stiffness" or "position"; force_penalty False drops the safety term of the
    reward, for the hybrid baseline's first stage; env_kwargs go to the env, e.g.
    ``render_mode="rgb_array"`` for ``scape-eval --video``). record_demos(n, seed, uncertainties,
    held_stiffness=None) returns a ``scape.demos.DemoSet`` of n successful scripted
    position-control episodes (with held_stiffness K: the script in stiffness control at
    k = K k_max, ``scape.demos.HeldStiffness``).
    """

    name: str                      # the CLI name: --env NAME
    gym_id: str                    # the Gymnasium id
    version: str                   # bumped when recorded data of the task stops being comparable
    sr_ref: float                  # the imitation regulator's SR_ref (paper A.1)
    k_max: float                   # the passive (position-control) stiffness, the unit of k
    steps: int                     # default exploration env steps per stage (the authors' budget)
    make: Callable[..., Any]
    record_demos: Callable[..., Any]
    description: str = ""
    # Env kwargs a demonstration file must have been recorded with (else it is refused).
    demo_env_kwargs: dict[str, Any] = field(default_factory=dict)


TASKS: dict[str, Task] = {}


def register_task(task: Task, entry_point: str | None, max_episode_steps: int,
                  gym_kwargs: dict[str, Any] | None = None) -> None:
    """Record ``task`` for the learner and register its env with Gymnasium (idempotent; no
    Gymnasium registration without an entry point: ``task.make`` builds the env itself)."""
    import gymnasium

    TASKS[task.name] = task
    if entry_point is not None and task.gym_id not in gymnasium.registry:
        gymnasium.register(id=task.gym_id, entry_point=entry_point,
                           max_episode_steps=max_episode_steps, kwargs=dict(gym_kwargs or {}))


def register_envs() -> None:
    """Import every task folder: registers its tasks and Gymnasium ids (idempotent)."""
    for package in TASK_PACKAGES:
        importlib.import_module(f"scape.tasks.{package}")


def get_task(name: str) -> Task:
    """The registered task called ``name``; :class:`UnknownTaskError` names the known ones."""
    register_envs()
    if name not in TASKS:
        raise UnknownTaskError(f"unknown env '{name}'; choose one of: {', '.join(sorted(TASKS))}")
    return TASKS[name]


def task_names() -> list[str]:
    register_envs()
    return sorted(TASKS)


def demo_recorder(module: str, attempts_per_demo: int, **fixed: Any) -> Callable[..., Any]:
    """``Task.record_demos`` for a task whose ``module`` (e.g. ``scape.tasks.block.demos``) has a
    ``record_demos(n, seed, uncertainties, max_attempts, held_stiffness, **env_kwargs)``: at most
    ``attempts_per_demo`` scripted attempts per kept demonstration, ``fixed`` env kwargs."""
    def record(n: int, seed: int, uncertainties: bool = False,
               held_stiffness: float | None = None, **env_kwargs: Any):
        recorder = importlib.import_module(module).record_demos
        return recorder(n=n, seed=seed, uncertainties=uncertainties,
                        max_attempts=attempts_per_demo * n, held_stiffness=held_stiffness,
                        **fixed, **env_kwargs)
    return record


def gym_maker(gym_id: str, **fixed: Any) -> Callable[..., Any]:
    """``Task.make`` for an env that takes ``control``, ``uncertainties`` and ``force_weight``."""
    def make(control: str, force_penalty: bool = True, **kwargs: Any):
        import gymnasium

        register_envs()
        options = {"control": control, "uncertainties": True, **fixed, **kwargs}
        if not force_penalty:
            options["force_weight"] = 0.0
        return gymnasium.make(gym_id, **options)
    return make
