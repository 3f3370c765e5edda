"""The demonstration file format (``.npz``).

A file holds n episodes of T steps of one task as arrays (dimensions and info entries are the
task's; the examples are NuFingers'):

=====================  ===============  ==========================================================
key                    shape            content
=====================  ===============  ==========================================================
``obs``                (n, T+1, d_obs)  observation vectors, the first from reset
``achieved_goal``      (n, T+1, d_goal) achieved goal as observed (NuFingers: object angle, rad)
``desired_goal``       (n, T+1, d_goal) desired goal
``actions``            (n, T, d_act)    actions as given to ``env.step`` (before failures)
``rewards``            (n, T)           rewards returned by ``env.step``
``info_<key>``         (n, T, ...)      what the task's reward reads (the env's
                                        ``reward_info_keys``; NuFingers: ``force_est`` (n, T, 2),
                                        ``joint_motion`` (n, T, 4))
``info_is_safe``       (n, T)           ground-truth force below the fragility threshold
``info_is_success``    (n, T)           kinematic goal reached
``episode_seed``       (n,)             seed of ``env.reset(seed=...)`` that replays the episode
``metadata``           ()               JSON string: env id and version, control mode, env kwargs
                                        (uncertainties, ...), base seed, script constants,
                                        attempts, augmentation
=====================  ===============  ==========================================================

``info_*`` entries at step t belong to the transition obs[t] -> obs[t+1]. With the same env
kwargs, ``env.reset(seed=episode_seed[i])`` followed by ``actions[i]`` replays episode i exactly.
"""
from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

PAPER_DEMOS = 25   # demonstration episodes per task (paper A.1)
# The first attempt's seed of every demonstration file recorded on demand (scape-train,
# scape-sweep) and scape-demos' default: never a run's seed, so that a file's name (task, number,
# held stiffness, env options) says all its content depends on, and a run's result does not depend
# on which run recorded the file first.
DEMO_SEED = 0


# Every file holds these per-step info entries; a task adds those its compute_reward reads
# (the env's ``reward_info_keys``), e.g. NuFingers ``force_est`` and ``joint_motion``.
REQUIRED_INFO_KEYS = ("is_safe", "is_success")
ARRAY_KEYS = ("obs", "achieved_goal", "desired_goal", "actions", "rewards", "episode_seed")
FORMAT_VERSION = 1


def recording_suffix(held_stiffness: float | str | None, n: int, uncertainties: bool = False) -> str:
    """What a default demonstration file's name adds for how it was recorded: ``_k<K>`` for a
    held stiffness K, ``_found`` for one the search found, ``_n<N>`` for N episodes other than
    the paper's, ``_unc`` for episodes recorded with the env's uncertainties on (``_k0.4_n100``,
    ``_found_n100_unc``)."""
    if isinstance(held_stiffness, str):
        held = f"_{held_stiffness}"
    else:
        held = f"_k{held_stiffness:g}" if held_stiffness else ""
    return held + (f"_n{n}" if n != PAPER_DEMOS else "") + ("_unc" if uncertainties else "")


@dataclass
class DemoSet:
    """Episodes stacked along axis 0; see the module docstring for the shapes."""

    obs: np.ndarray
    achieved_goal: np.ndarray
    desired_goal: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    info: dict[str, np.ndarray]
    episode_seed: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], metadata: dict[str, Any]) -> DemoSet:
        """A set from arrays named as in the file (``obs``, ..., ``info_<key>``)."""
        return cls(
            obs=arrays["obs"],
            achieved_goal=arrays["achieved_goal"],
            desired_goal=arrays["desired_goal"],
            actions=arrays["actions"],
            rewards=arrays["rewards"],
            info={k[len("info_"):]: v for k, v in arrays.items() if k.startswith("info_")},
            episode_seed=arrays["episode_seed"],
            metadata=metadata,
        )

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @property
    def horizon(self) -> int:
        return int(self.actions.shape[1])

    def first(self, n: int) -> DemoSet:
        """The first ``n`` episodes."""
        return DemoSet(obs=self.obs[:n], achieved_goal=self.achieved_goal[:n],
                       desired_goal=self.desired_goal[:n], actions=self.actions[:n],
                       rewards=self.rewards[:n], info={k: v[:n] for k, v in self.info.items()},
                       episode_seed=self.episode_seed[:n], metadata=dict(self.metadata))

    def validate(self) -> None:
        n, t = self.actions.shape[:2]
        expected = {
            "obs": (n, t + 1),
            "achieved_goal": (n, t + 1),
            "desired_goal": (n, t + 1),
            "rewards": (n, t),
            "episode_seed": (n,),
        }
        for key, lead in expected.items():
            shape = getattr(self, key).shape
            if shape[: len(lead)] != lead:
                raise ValueError(f"demo array '{key}' has shape {shape}, expected leading {lead}")
        for key in REQUIRED_INFO_KEYS:
            if key not in self.info:
                raise ValueError(f"demo info lacks '{key}'")
        for key in self.info:
            if self.info[key].shape[:2] != (n, t):
                raise ValueError(f"demo info '{key}' has shape {self.info[key].shape}, expected ({n}, {t}, ...)")


def save_demos(path: str | Path, demos: DemoSet) -> Path:
    demos.validate()
    path = Path(path)
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    metadata = dict(demos.metadata, format_version=FORMAT_VERSION)
    arrays = {
        "obs": demos.obs,
        "achieved_goal": demos.achieved_goal,
        "desired_goal": demos.desired_goal,
        "actions": demos.actions,
        "rewards": demos.rewards,
        "episode_seed": demos.episode_seed,
        **{"info_" + k: v for k, v in demos.info.items()},
    }
    # a stop mid-write leaves no half-written file; runs recording the same file at once do not
    # share the temporary one
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as f:
            np.savez_compressed(f, metadata=np.array(json.dumps(metadata, sort_keys=True)), **arrays)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def read_demo_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of a demonstration file, without reading its arrays; ValueError (one line)
    for a file that is not one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return json.loads(str(data["metadata"]))
    except (OSError, ValueError, EOFError, KeyError, AttributeError, TypeError,
            zipfile.BadZipFile) as error:
        raise ValueError(f"{path} is not a SCAPE demonstration file (an .npz written by "
                         f"scape-demos): {type(error).__name__}") from None


def load_demos(path: str | Path) -> DemoSet:
    """Read a file written by :func:`save_demos`; ValueError (one line) for anything else."""
    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise ValueError(f"{path} is not a SCAPE demonstration file (an .npz written by "
                         f"scape-demos): {type(error).__name__}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"{path} is not a SCAPE demonstration file (an .npz written by scape-demos)")
    with data:
        missing = [k for k in ARRAY_KEYS + ("metadata",) if k not in data]
        if missing:
            raise ValueError(f"{path} is not a SCAPE demo file: missing {missing}")
        arrays = {k: data[k] for k in data.files if k in ARRAY_KEYS or k.startswith("info_")}
        demos = DemoSet.from_arrays(arrays, json.loads(str(data["metadata"])))
    demos.validate()
    return demos
