"""The paper's uncertainties (A.3), switchable per kind, and the action check every task shares."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

CONTROL_FAILURE_PROBABILITY = 0.1  # per step, the previous action is applied instead of the new one


@dataclass(frozen=True)
class Uncertainties:
    """Which of the paper's uncertainties are on (A.3); all by default."""

    observation_noise: bool = True
    velocity_perturbation: bool = True
    control_failure: bool = True

    @classmethod
    def from_arg(cls, value: bool | Mapping[str, bool] | Uncertainties) -> Uncertainties:
        if isinstance(value, Uncertainties):
            return value
        if isinstance(value, bool):
            return cls(value, value, value)
        if isinstance(value, Mapping):
            known = {f.name for f in fields(cls)}
            unknown = set(value) - known
            if unknown:
                raise ValueError(f"unknown uncertainties {sorted(unknown)}; known: {sorted(known)}")
            return cls(**{k: bool(v) for k, v in value.items()})
        raise ValueError(f"uncertainties must be a bool, a mapping or Uncertainties, got {value!r}")

    def as_dict(self) -> dict[str, bool]:
        return asdict(self)


def checked_action(action: Any, n: int, control: str) -> np.ndarray:
    """``action`` as a float64 array of shape (n,), clipped to [-1, 1]; ValueError (one line) for
    a wrong shape or a non-finite entry (never clipped silently)."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"action must be an array of {n} numbers, got {action!r}") from error
    if a.shape != (n,):
        raise ValueError(f"action must have shape ({n},) in control={control!r}, got {a.shape}")
    values = a.tolist()   # a handful of numbers: Python scalars are cheaper than numpy calls here
    if not all(map(math.isfinite, values)):
        raise ValueError(f"action must be finite, got {a}")
    return np.array([min(max(x, -1.0), 1.0) for x in values])
