"""What every task env shares: its control mode, its uncertainties, its off-screen view, and the
checks of the numbers it is made with (one-line ``ValueError``s, never a silent clip)."""
from __future__ import annotations

import math
from collections.abc import Mapping

import gymnasium as gym
import numpy as np

from scape.tasks.scene_view import SceneView
from scape.tasks.uncertainties import Uncertainties

CONTROLS = ("stiffness", "position")
RENDER_MODES = (None, "rgb_array")
# What the C++ law's force estimate reads (ControllerConfig.force_estimate, docs/controller.md):
# the spring's deflection (default) or the force the law commands (the authors' reading).
FORCE_ESTIMATES = ("deflection", "commanded")


def require_positive(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is finite and > 0."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def require_non_negative(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is finite and >= 0."""
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def require_choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    """``value``, or a ValueError naming ``name`` and the choices unless it is one of them."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


class TaskEnv(gym.Env):
    """Base of the task envs. A subclass calls :meth:`_init_task` first in its constructor, and
    sets ``self._view`` (a :class:`SceneView`) and ``self.data`` once its model is built."""

    _view: SceneView
    data: object

    def _init_task(self, control: str, uncertainties: bool | Mapping[str, bool] | Uncertainties,
                   render_mode: str | None) -> None:
        if control not in CONTROLS:
            raise ValueError(f"control must be 'stiffness' or 'position', got {control!r}")
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.control = control
        self.stiffness = control == "stiffness"
        self.uncertainties = Uncertainties.from_arg(uncertainties)
        self.render_mode = render_mode

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self._view.render(self.data)

    def close(self) -> None:
        self._view.close()
