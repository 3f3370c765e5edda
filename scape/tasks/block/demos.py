"""Scripted position-control demonstrations for Block (after the authors' demo generation script).

The script completes the pick-and-place with no regard for fragility: the gripper closes fully
(g = -1 at k = k_max: about 250 N per finger, so the 300 N limit on their sum is exceeded), as the
paper's demonstrations do. Stages, with o_rel = object - grip and goal_rel = goal - object as
observed:

1. above: ``a = [12 (o_rel + 0.05 z), +1]`` (open) until ``|o_rel + 0.05 z| < 0.01``;
2. descend and close: ``a = [6 o_rel, -(t - t_2) / 15]`` (the close ramps in over 15 steps)
   until ``|o_rel| < 0.01``;
3. carry: ``a = [6 goal_rel, -1]`` until ``|goal_rel| < 0.01``;
4. hold: ``a = [0, 0, 0, -1]`` to the end.

Only successful episodes are kept (final object within the env's goal distance).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from scape.demos.recording import Policy, record_demos as _record_demos
from scape.demos.schema import DemoSet
from scape.tasks.block.env import ENV_ID, ENV_VERSION

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class BlockDemoScript:
    approach_height: float = 0.05   # m above the object before descending
    approach_gain: float = 12.0
    descend_gain: float = 6.0
    carry_gain: float = 6.0
    tolerance: float = 0.01         # m, stage switches
    close_ramp_steps: int = 15
    close: float = -1.0             # the full close

    def start(self) -> Policy:
        stage, t, t_close = 0, 0, 0

        def act(obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
            nonlocal stage, t, t_close
            o = obs["observation"]
            o_rel, goal_rel = o[3:6], o[8:11]
            if stage == 0 and np.linalg.norm(o_rel + self.approach_height * _UP) < self.tolerance:
                stage, t_close = 1, t
            elif stage == 1 and np.linalg.norm(o_rel) < self.tolerance:
                stage = 2
            elif stage == 2 and np.linalg.norm(goal_rel) < self.tolerance:
                stage = 3
            t += 1
            if stage == 0:
                return np.append(self.approach_gain * (o_rel + self.approach_height * _UP), 1.0)
            if stage == 1:
                ramp = min(1.0, (t - 1 - t_close) / self.close_ramp_steps)
                return np.append(self.descend_gain * o_rel, self.close * ramp)
            if stage == 2:
                return np.append(self.carry_gain * goal_rel, self.close)
            return np.array([0.0, 0.0, 0.0, self.close])
        return act


def record_demos(n: int = 25, seed: int = 0, uncertainties: bool | dict[str, bool] = False,
                 script: BlockDemoScript | None = None, max_attempts: int | None = None,
                 keep_failures: bool = False, **env_kwargs: Any) -> DemoSet:
    """Records ``n`` scripted position-control episodes of ``scape/Block-v0`` (see
    :func:`scape.demos.recording.record_demos`)."""
    return _record_demos(ENV_ID, ENV_VERSION, script or BlockDemoScript(), n=n, seed=seed,
                         uncertainties=uncertainties, max_attempts=max_attempts,
                         keep_failures=keep_failures, **env_kwargs)
