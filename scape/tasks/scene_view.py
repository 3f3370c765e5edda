"""The off-screen view behind every task env's ``render()``: one ``mujoco.Renderer``, made on the
first frame (so envs that never render never open a GL context), and the task's camera."""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class FreeCamera:
    """A camera that is not in the model: looking at ``lookat`` from ``distance`` (m), ``azimuth``
    and ``elevation`` (degrees), as ``mujoco.MjvCamera``."""
    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float

    def to_mjv(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.lookat[:] = self.lookat
        camera.distance, camera.azimuth, camera.elevation = self.distance, self.azimuth, self.elevation
        return camera


class SceneView:
    """``render(data)`` -> an (height, width, 3) uint8 frame of the model seen by ``camera`` (a
    camera name of the model, or a :class:`FreeCamera`)."""

    def __init__(self, model: mujoco.MjModel, size: tuple[int, int], camera: str | FreeCamera) -> None:
        self._model, self._size = model, size
        self._camera = camera.to_mjv() if isinstance(camera, FreeCamera) else camera
        self._renderer: mujoco.Renderer | None = None

    def render(self, data: mujoco.MjData) -> np.ndarray:
        if self._renderer is None:
            height, width = self._size
            self._renderer = mujoco.Renderer(self._model, height=height, width=width)
        self._renderer.update_scene(data, camera=self._camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
