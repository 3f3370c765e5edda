"""Demonstrations for the learner: loading, the stiffness augmentation, making them when absent.

In memory a demonstration set is a dict of arrays with a leading episode axis:

    observation   (N, T + 1, obs_dim)
    achieved_goal (N, T + 1, goal_dim)
    desired_goal  (N, T, goal_dim)
    action        (N, T, action_dim)
    info          {key: (N, T, ...)}     per-step info, what compute_reward needs (force_est, ...)
    metadata      dict                   env id, control mode, seed, ...

**Augmentation** (the paper's key step, ``augment_to_stiffness``): a position servo moves with its
passive stiffness, so a position-control demonstration is a valid stiffness-control demonstration
with k = k_lim = k_max: append [k_max, k_max] to every observation and zero stiffness changes
[0, 0] to every action.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

_ALIASES = {
    "observation": ("observation", "observations", "obs", "o"),
    "achieved_goal": ("achieved_goal", "achieved_goals", "ag"),
    "desired_goal": ("desired_goal", "desired_goals", "g"),
    "action": ("action", "actions", "acts", "u"),
}


class DemoError(ValueError):
    """A demonstration file that cannot be used."""


def augment_to_stiffness(demos: dict, k_max: float) -> dict:
    """Position-control demonstrations -> stiffness-control ones (k = k_lim = k_max, dk = 0)."""
    obs = demos["observation"]
    act = demos["action"]
    k = np.full(obs.shape[:-1] + (2,), k_max, obs.dtype)
    out = dict(demos)
    out["observation"] = np.concatenate([obs, k], axis=-1)
    out["action"] = np.concatenate([act, np.zeros(act.shape[:-1] + (2,), act.dtype)], axis=-1)
    meta = dict(demos.get("metadata", {}))
    meta.update(augmented=True, control="stiffness", recorded_control=meta.get("control", "position"))
    out["metadata"] = meta
    return out


def save_demos(path: str | os.PathLike, demos: dict) -> None:
    arrays = {k: demos[k] for k in ("observation", "achieved_goal", "desired_goal", "action")}
    for key, value in demos["info"].items():
        arrays[f"info_{key}"] = value
    arrays["metadata"] = np.array(json.dumps(demos.get("metadata", {})))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_demos(path: str | os.PathLike) -> dict:
    """Read a demonstration .npz (the learner's schema or the demo generator's)."""
    path = Path(path)
    if not path.is_file():
        raise DemoError(f"demonstration file {path} not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            files = {k: data[k] for k in data.files}
    except Exception as error:  # noqa: BLE001 - any unreadable file is a user error here
        raise DemoError(f"cannot read demonstrations {path}: {error}") from None
    out: dict = {}
    for key, names in _ALIASES.items():
        for name in names:
            if name in files:
                out[key] = np.asarray(files[name], np.float32)
                break
        else:
            raise DemoError(f"{path} has no '{key}' array (found: {', '.join(sorted(files))})")
    info = {}
    for name, value in files.items():
        for prefix in ("info_", "info/", "info."):
            if name.startswith(prefix):
                info[name[len(prefix):]] = np.asarray(value, np.float32)
    out["info"] = info
    meta = {}
    if "metadata" in files:
        try:
            meta = json.loads(str(files["metadata"]))
        except json.JSONDecodeError:
            meta = {}
    out["metadata"] = meta
    return _check(out, path)


def _check(demos: dict, path) -> dict:
    obs, ag, g, act = (demos[k] for k in ("observation", "achieved_goal", "desired_goal", "action"))
    if obs.ndim != 3 or act.ndim != 3:
        raise DemoError(f"{path}: expected arrays (episodes, steps, dim)")
    n, T = act.shape[:2]
    if g.shape[1] == T + 1:
        demos["desired_goal"] = g = g[:, :T]
    if obs.shape[:2] != (n, T + 1) or ag.shape[:2] != (n, T + 1) or g.shape[:2] != (n, T):
        raise DemoError(f"{path}: inconsistent shapes obs {obs.shape}, achieved_goal {ag.shape}, "
                        f"desired_goal {g.shape}, action {act.shape}")
    for key, value in demos["info"].items():
        if value.shape[:2] != (n, T):
            raise DemoError(f"{path}: info '{key}' has shape {value.shape}, expected ({n}, {T}, ...)")
    return demos


def generate_nufingers_demos(n: int, seed: int, path: str | os.PathLike) -> None:
    """Record n scripted position-control demonstrations of NuFingers (``scape.demos``) to path.

    As the authors did, the demonstrations are recorded without uncertainties (domain randomisation
    stays on); ``scape-demos --env nufingers --n 25 --out FILE`` writes the same file.
    """
    try:
        from scape.demos import record_demos
        from scape.demos import save_demos as save_demo_set
    except ImportError as error:
        raise DemoError(f"the NuFingers demo generator is not available ({error})") from None
    try:
        demos = record_demos(n=n, seed=seed)
    except RuntimeError as error:
        raise DemoError(f"making demonstrations failed: {error}") from None
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_demo_set(path, demos)
