"""Running mean / standard deviation of observations and goals.

As in the reference DDPG+HER setup: inputs are first clipped to +-200, then normalised with the
running statistics, the standard deviation floored at 0.01, and the result clipped to +-5.
Statistics accumulate in float64 (sum, sum of squares, count); a float32 torch copy is refreshed
after each update so the learner normalises batches without leaving torch.
"""
from __future__ import annotations

import numpy as np
import torch


class Normalizer:
    def __init__(self, size: int, clip_range: float = 5.0, std_floor: float = 0.01,
                 input_clip: float = 200.0):
        self.size = int(size)
        self.clip_range = float(clip_range)
        self.std_floor = float(std_floor)
        self.input_clip = float(input_clip)
        self.sum = np.zeros(self.size, np.float64)
        self.sumsq = np.zeros(self.size, np.float64)
        self.count = 0.0
        self.mean = np.zeros(self.size, np.float64)
        self.std = np.ones(self.size, np.float64)
        self._refresh_torch()

    # -- statistics ------------------------------------------------------------------------
    def update(self, values: np.ndarray) -> None:
        values = np.asarray(values, np.float64).reshape(-1, self.size)
        values = np.clip(values, -self.input_clip, self.input_clip)
        self.sum += values.sum(axis=0)
        self.sumsq += np.square(values).sum(axis=0)
        self.count += values.shape[0]
        self.mean = self.sum / max(self.count, 1.0)
        var = self.sumsq / max(self.count, 1.0) - np.square(self.mean)
        self.std = np.sqrt(np.maximum(np.square(self.std_floor), var))
        self._refresh_torch()

    def _refresh_torch(self) -> None:
        self.version = getattr(self, "version", 0) + 1   # lets cached copies notice a change
        self.mean_t = torch.as_tensor(self.mean, dtype=torch.float32)
        self.std_t = torch.as_tensor(self.std, dtype=torch.float32)

    # -- use -------------------------------------------------------------------------------
    def normalize_np(self, values: np.ndarray) -> np.ndarray:
        values = np.clip(np.asarray(values, np.float64), -self.input_clip, self.input_clip)
        return np.clip((values - self.mean) / self.std, -self.clip_range, self.clip_range)

    def normalize(self, values: torch.Tensor) -> torch.Tensor:
        values = values.clamp(-self.input_clip, self.input_clip)
        return ((values - self.mean_t) / self.std_t).clamp_(-self.clip_range, self.clip_range)

    # -- checkpoint ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"sum": torch.from_numpy(self.sum.copy()), "sumsq": torch.from_numpy(self.sumsq.copy()),
                "count": float(self.count), "clip_range": self.clip_range,
                "std_floor": self.std_floor, "input_clip": self.input_clip}

    def load_state_dict(self, state: dict) -> None:
        self.sum = state["sum"].numpy().astype(np.float64).copy()
        self.sumsq = state["sumsq"].numpy().astype(np.float64).copy()
        self.count = float(state["count"])
        self.clip_range = float(state["clip_range"])
        self.std_floor = float(state["std_floor"])
        self.input_clip = float(state["input_clip"])
        self.mean = self.sum / max(self.count, 1.0)
        var = self.sumsq / max(self.count, 1.0) - np.square(self.mean)
        self.std = np.sqrt(np.maximum(np.square(self.std_floor), var))
        if self.count == 0:
            self.std = np.ones(self.size, np.float64)
        self._refresh_torch()
