"""Running mean / standard deviation of observations and goals, and the one normalisation formula.

As in the reference DDPG+HER setup: inputs are first clipped to +-200, then normalised with the
running statistics, the standard deviation floored at 0.01, and the result clipped to +-5.
Statistics accumulate in float64 (sum, sum of squares, count; the authors' normaliser is synced
across MPI workers, here it sees every worker's episodes); float32 copies (torch and numpy) are
refreshed after each update. ``normalize`` is the formula, written once: training (torch batches),
acting (numpy, one observation per env step) and the exported TorchScript policy all call it.
"""
from __future__ import annotations

import numpy as np
import torch


def normalize(values, mean, std, input_clip: float, clip_range: float):
    """clip((clip(values, +-input_clip) - mean) / std, +-clip_range).

    ``values``, ``mean`` and ``std`` are all torch tensors or all numpy arrays (the same operators
    serve both; TorchScript reads the unannotated arguments as tensors).
    """
    return ((values.clip(-input_clip, input_clip) - mean) / std).clip(-clip_range, clip_range)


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
        self._refresh()

    # -- statistics ------------------------------------------------------------------------
    def update(self, values: np.ndarray) -> None:
        values = np.asarray(values, np.float64).reshape(-1, self.size)
        values = np.clip(values, -self.input_clip, self.input_clip)
        self.sum += values.sum(axis=0)
        self.sumsq += np.square(values).sum(axis=0)
        self.count += values.shape[0]
        self._refresh()

    def _refresh(self) -> None:
        """Mean and floored std from the sums (std 1 before any data), and their float32 copies."""
        self.mean = self.sum / max(self.count, 1.0)
        var = self.sumsq / max(self.count, 1.0) - np.square(self.mean)
        self.std = np.sqrt(np.maximum(np.square(self.std_floor), var))
        if self.count == 0:
            self.std = np.ones(self.size, np.float64)
        self.version = getattr(self, "version", 0) + 1   # lets cached copies notice a change
        self.mean_t = torch.as_tensor(self.mean, dtype=torch.float32)
        self.std_t = torch.as_tensor(self.std, dtype=torch.float32)
        self.mean_np, self.std_np = self.mean_t.numpy(), self.std_t.numpy()

    # -- use -------------------------------------------------------------------------------
    def normalize(self, values: torch.Tensor) -> torch.Tensor:
        """A torch batch (training)."""
        return normalize(values, self.mean_t, self.std_t, self.input_clip, self.clip_range)

    def normalize_np(self, values: np.ndarray) -> np.ndarray:
        """One float32 numpy observation (acting)."""
        return normalize(np.asarray(values, np.float32), self.mean_np, self.std_np,
                         self.input_clip, self.clip_range)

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
        self._refresh()
