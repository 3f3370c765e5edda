"""Scripted position-control demonstrations for Chip (after the authors' demo generation script).

The script completes the kinematic task with no regard for fragility: once the fingertip is in the
chip, the wrist presses with its full relative command (a2 = 1 at k = k_max). Stages, with
o_rel = chip - grip and goal_rel = goal - chip as observed (the slide WRJ2 moves down the incline,
so its action is -(y + z) of a world offset):

1. reach: ``a = [-3 (o_y + o_z), 3 o_x, 0.05]`` until ``|o_rel| < 0.02``;
2. slide: ``a = [-3 (g_y + g_z), 3 g_x, 1]`` until ``|goal_rel| < 0.01``;
3. hold: ``a = [0, 0, 1]`` to the end.

``aim_offset_x`` (0 by default, as the authors' script) shifts the point aimed at along x. Only
successful episodes are kept (final chip within the env's goal distance); in this model, as in the
authors' own, nearly every attempt succeeds, and crushes the chip on the way.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from scape.demos.recording import Policy, record_demos as _record_demos
from scape.demos.schema import DemoSet
from scape.tasks.chip.env import ENV_ID, ENV_VERSION


@dataclass(frozen=True)
class ChipDemoScript:
    gain: float = 3.0
    reach_tolerance: float = 0.02   # m
    goal_tolerance: float = 0.01    # m
    reach_press: float = 0.05       # a2 while reaching
    slide_press: float = 1.0        # a2 while sliding and holding: the full press
    aim_offset_x: float = 0.0       # m

    def start(self) -> Policy:
        stage = 0
        offset = np.array([self.aim_offset_x, 0.0, 0.0])

        def act(obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
            nonlocal stage
            o = obs["observation"]
            o_rel, goal_rel = o[3:6] + offset, o[7:10]
            if stage == 0 and np.linalg.norm(o_rel) < self.reach_tolerance:
                stage = 1
            elif stage == 1 and np.linalg.norm(goal_rel) < self.goal_tolerance:
                stage = 2
            if stage == 0:
                return np.array([-self.gain * (o_rel[1] + o_rel[2]), self.gain * o_rel[0], self.reach_press])
            if stage == 1:
                return np.array([-self.gain * (goal_rel[1] + goal_rel[2]), self.gain * goal_rel[0],
                                 self.slide_press])
            return np.array([0.0, 0.0, self.slide_press])
        return act


def record_demos(n: int = 25, seed: int = 0, uncertainties: bool | dict[str, bool] = False,
                 script: ChipDemoScript | None = None, max_attempts: int | None = None,
                 keep_failures: bool = False, **env_kwargs: Any) -> DemoSet:
    """Records ``n`` scripted position-control episodes of ``scape/Chip-v0`` (see
    :func:`scape.demos.recording.record_demos`)."""
    return _record_demos(ENV_ID, ENV_VERSION, script or ChipDemoScript(), n=n, seed=seed,
                         uncertainties=uncertainties, max_attempts=max_attempts,
                         keep_failures=keep_failures, **env_kwargs)
