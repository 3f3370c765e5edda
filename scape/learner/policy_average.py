"""The exported policy as an average of the actor's weights over the end of a stage.

A method option beyond the paper (``scape-train --policy-average F``, docs/learner.md): the actor
is sampled at the end of each of the stage's last ``ceil(F x epochs)`` epochs and the exported
``policy.pt`` carries the mean of those weights (Polyak-Ruppert averaging; stochastic weight
averaging, Izmailov et al. 2018, Nikishin et al. 2018 for RL). Training is not changed: the
averaged weights only leave the run through the export. With the observation normaliser the
export takes the latest statistics.
"""
from __future__ import annotations

import math

import torch
from torch import nn


def first_averaged_epoch(fraction: float, epochs: int) -> int:
    """The first epoch (1-based, within the stage) whose actor enters the average; one past the
    stage when ``fraction`` is 0 (no averaging)."""
    if fraction <= 0.0:
        return epochs + 1
    return epochs - min(epochs, math.ceil(fraction * epochs)) + 1


class WeightAverage:
    """A running mean of a module's floating-point tensors (parameters and buffers)."""

    def __init__(self) -> None:
        self.count = 0
        self._mean: dict[str, torch.Tensor] = {}

    def add(self, module: nn.Module) -> None:
        self.count += 1
        with torch.no_grad():
            for name, value in module.state_dict().items():
                if not value.is_floating_point():
                    continue
                if name not in self._mean:
                    self._mean[name] = value.detach().clone()
                else:
                    self._mean[name].lerp_(value, 1.0 / self.count)

    def mean(self) -> dict[str, torch.Tensor]:
        """The averaged tensors by state_dict name; empty before the first ``add``."""
        return dict(self._mean)

    def state_dict(self) -> dict:
        return {"count": self.count, "mean": {k: v.clone() for k, v in self._mean.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.count = int(state["count"])
        self._mean = {k: v.clone() for k, v in state["mean"].items()}
