"""Scripted position-control demonstrations for NuFingers (after the authors' script, B.3.6).

The script completes the kinematic task with no regard for fragility, in three stages:

1. squeeze: ``a = (squeeze_action, 0)`` until the ground-truth grasp force exceeds
   ``contact_force``;
2. rotate: ``a = (0, sign(phi_goal - phi))`` until ``|phi_goal - phi| < rotate_tolerance``;
3. close fully and hold: ``a = (-1, clip(hold_gain (phi_goal - phi), -1, 1))`` to the end.

The authors' constants are (-0.1, 2 N) for stage 1, (-0.8, 0.7 sign) for stage 2 and (-1, 0) for
stage 3. They suit a stiff position servo; with the series-elastic model here the squeeze builds force
slowly (about 34 N/m radially), a radial push while rotating wedges the fingers against the faces,
and holding the tangential set-point lets the bands turn the object back. The constants below were
tuned so that most episodes succeed (docs/nufingers_env.md gives the rates). Only successful episodes
are kept (final |phi_goal - phi| < the env's success threshold).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from scape.demos.recording import Policy
from scape.demos.recording import record_demos as _record_demos
from scape.demos.schema import DemoSet
from scape.tasks.nufingers.env import ENV_ID, ENV_VERSION


@dataclass(frozen=True)
class NuFingersDemoScript:
    squeeze_action: float = -0.5
    contact_force: float = 1.0  # N, filtered ground truth
    rotate_radial: float = 0.0
    rotate_tangential: float = 1.0
    rotate_tolerance: float = 0.01  # rad
    hold_radial: float = -1.0
    hold_gain: float = 5.0  # per rad

    def action(self, stage: int, error: float) -> np.ndarray:
        if stage == 0:
            return np.array([self.squeeze_action, 0.0])
        if stage == 1:
            return np.array([self.rotate_radial, self.rotate_tangential * np.sign(error)])
        return np.array([self.hold_radial, float(np.clip(self.hold_gain * error, -1.0, 1.0))])

    def next_stage(self, stage: int, error: float, force_true: float) -> int:
        if stage == 0 and force_true > self.contact_force:
            return 1
        if stage == 1 and abs(error) < self.rotate_tolerance:
            return 2
        return stage

    def start(self) -> Policy:
        """A policy for one episode: the stage machine starts at the squeeze."""
        stage = 0

        def act(obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
            nonlocal stage
            error = float(obs["desired_goal"][0] - obs["achieved_goal"][0])
            stage = self.next_stage(stage, error, info["force_true"])
            return self.action(stage, error)
        return act


def record_demos(n: int = 25, seed: int = 0, uncertainties: bool | dict[str, bool] = False,
                 script: NuFingersDemoScript | None = None, max_attempts: int | None = None,
                 keep_failures: bool = False, transmission: str = "series_spring",
                 **env_kwargs: Any) -> DemoSet:
    """Records ``n`` scripted position-control episodes of ``scape/NuFingers-v0`` (see
    :func:`scape.demos.recording.record_demos`); domain randomisation stays on. The transmission
    is always written to the file's env kwargs, so training can refuse the other one's demos."""
    return _record_demos(ENV_ID, ENV_VERSION, script or NuFingersDemoScript(), n=n, seed=seed,
                         uncertainties=uncertainties, max_attempts=max_attempts,
                         keep_failures=keep_failures, transmission=transmission, **env_kwargs)


