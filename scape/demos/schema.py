"""The demonstration file format (``.npz``).

A file holds n episodes of T steps (T = 75 for NuFingers) as arrays:

=====================  ===============  ==========================================================
key                    shape            content
=====================  ===============  ==========================================================
``obs``                (n, T+1, d_obs)  observation vectors, the first from reset
``achieved_goal``      (n, T+1, 1)      object angle phi as observed (rad)
``desired_goal``       (n, T+1, 1)      goal angle (rad)
``actions``            (n, T, d_act)    actions as given to ``env.step`` (before failures)
``rewards``            (n, T)           rewards returned by ``env.step``
``info_force_est``     (n, T, 2)        estimated radial forces [F_L, F_R] (N)
``info_joint_motion``  (n, T, 4)        joint motion per step [L1, L2, R1, R2] (rad)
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
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

INFO_KEYS = ("force_est", "joint_motion", "is_safe", "is_success")
ARRAY_KEYS = ("obs", "achieved_goal", "desired_goal", "actions", "rewards", "episode_seed") + tuple(
    "info_" + k for k in INFO_KEYS
)
FORMAT_VERSION = 1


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
            info={k: arrays["info_" + k] for k in INFO_KEYS},
            episode_seed=arrays["episode_seed"],
            metadata=metadata,
        )

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @property
    def horizon(self) -> int:
        return int(self.actions.shape[1])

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
        for key in INFO_KEYS:
            if key not in self.info:
                raise ValueError(f"demo info lacks '{key}'")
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
        **{"info_" + k: demos.info[k] for k in INFO_KEYS},
    }
    with path.open("wb") as f:
        np.savez_compressed(f, metadata=np.array(json.dumps(metadata, sort_keys=True)), **arrays)
    return path


def load_demos(path: str | Path) -> DemoSet:
    with np.load(Path(path), allow_pickle=False) as data:
        missing = [k for k in ARRAY_KEYS + ("metadata",) if k not in data]
        if missing:
            raise ValueError(f"{path} is not a SCAPE demo file: missing {missing}")
        demos = DemoSet.from_arrays({k: data[k] for k in ARRAY_KEYS}, json.loads(str(data["metadata"])))
    demos.validate()
    return demos
