"""Demonstrations for the learner: read a ``scape.demos`` file, augment it, lay it out for the buffer.

The file format, the scripted generator and the paper's augmentation (position-control pairs become
stiffness-control pairs with k = k_lim = k_max) live in ``scape.demos``; this module only adapts a
:class:`scape.demos.DemoSet` to the arrays the replay buffer stores, with a leading episode axis:

    observation   (N, T + 1, obs_dim)
    achieved_goal (N, T + 1, goal_dim)
    desired_goal  (N, T, goal_dim)
    action        (N, T, action_dim)
    info          {key: (N, T, ...)}     per-step info, what compute_reward needs (force_est, ...)
    metadata      dict                   env id, control mode, seed, ...
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from scape.demos import DemoSet, augment_to_stiffness, load_demos, replay_on_ladder, save_demos
from scape.demos.recording import StiffnessExploration
from scape.demos.schema import DEMO_SEED
from scape.demos.stiffness_search import FOUND, find_held_stiffness


class DemoError(ValueError):
    """A demonstration file that cannot be used."""


def load_for_training(path: str | os.PathLike, augment: bool,
                      required_env_kwargs: dict[str, Any] | None = None,
                      env_defaults: dict[str, Any] | None = None,
                      held_stiffness: float | str | None = None, uncertainties: bool = False,
                      env_version: int | None = None, episodes: int | None = None,
                      rungs: int = 1, dims: tuple[int, int] | None = None) -> dict:
    """Read demonstrations (the first ``episodes`` of the file, when given); with ``augment``,
    turn position-control ones into stiffness-control ones: the paper's augmentation with
    ``rungs`` = 1, else each replayed on a ladder of ``rungs`` held stiffnesses
    (``scape.demos.stiffness_ladder``; ``episodes * rungs`` episodes). ``dims``: the (obs, action)
    dimensions the run needs, checked before any replay.

    ``required_env_kwargs`` (the task's ``demo_env_kwargs`` and the run's env options): refuse
    demonstrations recorded with another value of one of these env kwargs, or of an env option
    in ``env_defaults`` (a file without a kwarg was recorded with its default; without a default,
    with the value required). ``held_stiffness`` K: refuse a file not recorded at k = K k_max;
    ``"found"``: one not recorded at a stiffness ``scape.demos.stiffness_search`` found.
    ``uncertainties``: refuse a file recorded without every uncertainty of the env on.
    ``env_version``: refuse a file recorded with another version of the env (its goals or rewards
    mean something else there)."""
    path = Path(path)
    if not path.is_file():
        raise DemoError(f"demonstration file {path} not found")
    try:
        demos = load_demos(path)
    except Exception as error:  # noqa: BLE001 - any unreadable file is a user error here
        raise DemoError(f"cannot read demonstrations {path}: {error}") from None
    recorded_version = demos.metadata.get("env_version")
    if env_version is not None and recorded_version != env_version:
        raise DemoError(f"demonstrations {path} were recorded with version {recorded_version} of "
                        f"{demos.metadata.get('env_id', 'the env')}, this is version {env_version}; "
                        "remake them (delete the file, or scape-demos --force)")
    recorded_kwargs = demos.metadata.get("env_kwargs") or {}
    defaults = dict(env_defaults or {})
    required = {**defaults, **(required_env_kwargs or {})}
    for key, value in required.items():
        recorded = recorded_kwargs.get(key, defaults.get(key, value))
        if recorded != value:
            raise DemoError(f"demonstrations {path} were recorded with {key}={recorded!r}, this env "
                            f"has {key}={value!r}; pass --demos with a file of this env (made "
                            "there when absent)")
    recorded_held = demos.metadata.get("held_stiffness")
    if held_stiffness == FOUND:
        _check_found(path, demos.metadata)
    elif held_stiffness is not None and recorded_held != held_stiffness:
        made = "by the paper's augmentation" if recorded_held is None else f"at k = {recorded_held:g} k_max"
        raise DemoError(f"demonstrations {path} were recorded {made}, not at k = {held_stiffness:g} "
                        "k_max (--demo-stiffness); pass --demos with another file (made there when absent)")
    if uncertainties and not _recorded_with_uncertainties(demos.metadata):
        raise DemoError(f"demonstrations {path} were recorded without the env's uncertainties "
                        "(--demo-uncertainties, the default); pass --demos with a file recorded "
                        "with them (scape-demos --uncertainties), or --no-demo-uncertainties")
    augmenting = augment and demos.metadata.get("control") == "position"
    if dims is not None:
        grown = 2 if augmenting else 0   # the augmentation appends [k, k_lim] and [a_k, a_klim]
        have = (demos.obs.shape[-1] + grown, demos.actions.shape[-1] + grown)
        if have != tuple(dims):
            raise DemoError(f"demonstrations {path} have obs/action dims {have[0]}/{have[1]}, the "
                            f"env needs {dims[0]}/{dims[1]}: wrong env or control mode")
    if episodes is not None:
        if len(demos) < episodes:
            raise DemoError(f"demonstrations {path} hold {len(demos)} episodes, the run clones "
                            f"{episodes} (--n-demos): record more (scape-demos --n {episodes}) "
                            "or give fewer")
        demos = demos.first(episodes)
    if augmenting:
        demos = augment_to_stiffness(demos) if rungs == 1 else replay_on_ladder(demos, rungs)
    return as_buffer_arrays(demos)


def _recorded_with_uncertainties(metadata: dict[str, Any]) -> bool:
    """Whether the episodes were recorded with every uncertainty of the env on."""
    recorded = metadata.get("uncertainties", False)
    return all(recorded.values()) if isinstance(recorded, dict) else bool(recorded)


def _check_found(path: Path, metadata: dict[str, Any]) -> None:
    """Refuse demonstrations that are not the script at a found stiffness (one line)."""
    if "stiffness_search" in metadata:
        return
    recorded_held = metadata.get("held_stiffness")
    if metadata.get("control") == "position":
        raise DemoError(f"demonstrations {path} are position-control ones, not the script at a "
                        "found stiffness (--demo-stiffness found, the default); clone them with "
                        "--demo-stiffness paper (the paper's augmentation) or --demo-rungs N "
                        "(replayed on the ladder)")
    made = "in stiffness control" if recorded_held is None else f"at k = {recorded_held:g} k_max"
    raise DemoError(f"demonstrations {path} were recorded {made}, not at a found stiffness "
                    "(--demo-stiffness found, the default); pass --demos with another file "
                    "(made there when absent), or --demo-stiffness K for a file held at K")


def as_buffer_arrays(demos: DemoSet) -> dict:
    horizon = demos.horizon
    return {
        "observation": demos.obs.astype(np.float32),
        "achieved_goal": demos.achieved_goal.astype(np.float32),
        "desired_goal": demos.desired_goal[:, :horizon].astype(np.float32),
        "action": demos.actions.astype(np.float32),
        "info": {k: np.asarray(v, np.float32) for k, v in demos.info.items()},
        "metadata": dict(demos.metadata),
    }


def make_demo_file(task, n: int, path: str | os.PathLike,
                   env_kwargs: dict[str, Any] | None = None,
                   held_stiffness: float | str | None = None, seed: int = DEMO_SEED,
                   uncertainties: bool = False) -> None:
    """Record n scripted position-control demonstrations of ``task`` (a ``scape.tasks.Task``) to
    path, as ``scape-demos --env NAME --n N --out FILE [--env-kwargs ...] [--stiffness K|found]
    [--uncertainties]`` does (:func:`record_task_demos`)."""
    try:
        demos = record_task_demos(task, n, seed, env_kwargs, held_stiffness, uncertainties)
    except (RuntimeError, ValueError) as error:
        raise DemoError(f"making demonstrations failed: {error}") from None
    save_demos(path, demos)


def record_task_demos(task, n: int, seed: int, env_kwargs: dict[str, Any] | None = None,
                      held_stiffness: float | str | None = None,
                      uncertainties: bool = False,
                      stiffness_exploration: tuple[float, float] | None = None) -> DemoSet:
    """``task``'s n scripted demonstrations: in position control, or held at k = K k_max, or with
    ``held_stiffness`` ``"found"`` at the stiffness ``scape.demos.stiffness_search`` finds for
    these n episodes (the rungs tried in the metadata's ``stiffness_search``). With
    ``stiffness_exploration`` (noise, random) the held script plays that exploration on its
    stiffness entries, in the search too (``scape.demos.recording.StiffnessExploration``).
    RuntimeError or ValueError (one line) when the script cannot make them."""
    options: dict[str, Any] = {**(env_kwargs or {}), "uncertainties": uncertainties}
    recording = dict(options)
    if stiffness_exploration is not None:
        recording["stiffness_exploration"] = StiffnessExploration(*stiffness_exploration, seed=seed)
    search = None
    if held_stiffness == FOUND:
        held_stiffness, search = find_held_stiffness(
            lambda k: task.record_demos(n, seed, held_stiffness=k, keep_failures=True, **recording),
            k_lim_floor(task, options))
    demos = task.record_demos(n, seed, held_stiffness=held_stiffness, **recording)
    if search is not None:
        demos.metadata["stiffness_search"] = search
    return demos


def k_lim_floor(task, env_kwargs: dict[str, Any] | None = None) -> float:
    """The bottom of ``task``'s stiffness ladder: its env's k_lim floor (units of k_max)."""
    env = task.make("stiffness", **(env_kwargs or {}))
    try:
        return float(env.unwrapped.k_lim_floor)
    finally:
        env.close()
