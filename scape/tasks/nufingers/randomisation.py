"""Domain randomisation of the NuFingers object (SCAPE paper, A.3), applied to a compiled model.

At every reset the environment draws one :class:`ObjectParameters` and writes it into the
``mjModel`` in place, without recompiling from XML:

- band stiffness (both elastic bands, N/m): ``tendon_stiffness``;
- object width along the grasp direction: the block's ``geom_size[1]`` together with its collision
  bounds ``geom_rbound``, ``geom_aabb`` and its body's ``bvh_aabb`` (the broad and mid phases use
  them; stale bounds miss contacts) and the touch-sensor volume ``site_size``;
- object location perpendicular to the grasp direction (world x): ``body_pos`` of ``object_base``
  (hinge, block and band anchors move together). The controller is not told: its object centre
  stays at the nominal hinge position, as on the robot.

The object's mass and inertia are explicit in the MJCF, so resizing does not change them.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class RandomisationRanges:
    """Uniform ranges (low, high) of the paper's domain randomisation (A.3)."""

    band_stiffness: tuple[float, float] = (0.0, 100.0)  # N/m, each band
    # Distance from the hinge axis to each gripped face (m), i.e. the block's half-width along the
    # grasp direction. Default: the paper's "width U(15, 25) mm" read as this distance, which is
    # also the authors' code (0.02 +- 0.005 m). FULL_WIDTH_RANGES reads it as the full width.
    object_half_width: tuple[float, float] = (0.015, 0.025)
    object_offset: tuple[float, float] = (-0.005, 0.005)  # m, along world x (perpendicular to the grasp)


DEFAULT_RANGES = RandomisationRanges()
FULL_WIDTH_RANGES = RandomisationRanges(object_half_width=(0.0075, 0.0125))


@dataclass(frozen=True)
class ObjectParameters:
    band_stiffness: float  # N/m
    object_half_width: float  # m
    object_offset: float  # m, world x


def nominal_parameters(ranges: RandomisationRanges = DEFAULT_RANGES) -> ObjectParameters:
    """The middle of every range: the model used when domain randomisation is off."""
    return ObjectParameters(
        band_stiffness=float(np.mean(ranges.band_stiffness)),
        object_half_width=float(np.mean(ranges.object_half_width)),
        object_offset=float(np.mean(ranges.object_offset)),
    )


def sample_parameters(
    rng: np.random.Generator, ranges: RandomisationRanges = DEFAULT_RANGES, enabled: bool = True
) -> ObjectParameters:
    """Draws three uniforms from ``rng`` (always three, so that the random stream does not depend on
    ``enabled``) and returns the sampled parameters, or the nominal ones when not enabled."""
    u = rng.uniform(size=3)
    if not enabled:
        return nominal_parameters(ranges)

    def scale(x: float, bounds: tuple[float, float]) -> float:
        return float(bounds[0] + x * (bounds[1] - bounds[0]))

    return ObjectParameters(
        band_stiffness=scale(u[0], ranges.band_stiffness),
        object_half_width=scale(u[1], ranges.object_half_width),
        object_offset=scale(u[2], ranges.object_offset),
    )


class ObjectModelEditor:
    """Writes :class:`ObjectParameters` into a compiled NuFingers model (in place)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        block_geom: str = "object_block",
        touch_site: str = "object_touch",
        base_body: str = "object_base",
        bands: tuple[str, ...] = ("band_left", "band_right"),
    ) -> None:
        self.model = model
        self._geom = model.geom(block_geom).id
        self._site = model.site(touch_site).id
        self._body = model.body(base_body).id
        self._bands = [model.tendon(name).id for name in bands]
        # The block is the only collision geom of its body, so the body's bounding-volume tree (used
        # by the mid phase) is one leaf holding the block's box; it is resized with the block.
        block_body = model.geom_bodyid[self._geom]
        self._bvh = int(model.body_bvhadr[block_body])
        if model.body_bvhnum[block_body] != 1 or model.bvh_nodeid[self._bvh] != self._geom:
            raise ValueError(f"geom '{block_geom}' must be the only collision geom of its body")
        if np.any(model.geom_pos[self._geom] != 0.0) or np.any(model.geom_quat[self._geom] != [1, 0, 0, 0]):
            raise ValueError(f"geom '{block_geom}' must sit at its body's origin, unrotated")
        # Nominal values, captured once: every apply() starts from them, so nothing accumulates.
        self._base_pos = model.body_pos[self._body].copy()
        self._site_margin = model.site_size[self._site] - model.geom_size[self._geom]
        if model.geom_type[self._geom] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ValueError(f"geom '{block_geom}' must be a box")

    def apply(self, params: ObjectParameters) -> None:
        m = self.model
        if not params.object_half_width > 0.0:
            raise ValueError(f"object half-width must be > 0, got {params.object_half_width}")
        if not params.band_stiffness >= 0.0:
            raise ValueError(f"band stiffness must be >= 0, got {params.band_stiffness}")
        size = m.geom_size[self._geom]
        size[1] = params.object_half_width
        m.geom_rbound[self._geom] = float(np.linalg.norm(size))
        m.geom_aabb[self._geom, :3] = 0.0  # box: centred on the geom frame
        m.geom_aabb[self._geom, 3:] = size
        m.bvh_aabb[self._bvh, :3] = 0.0
        m.bvh_aabb[self._bvh, 3:] = size
        m.site_size[self._site] = size + self._site_margin
        m.body_pos[self._body] = self._base_pos + np.array([params.object_offset, 0.0, 0.0])
        for tendon in self._bands:
            m.tendon_stiffness[tendon] = params.band_stiffness

    def read(self) -> ObjectParameters:
        """The parameters currently in the model."""
        m = self.model
        return ObjectParameters(
            band_stiffness=float(m.tendon_stiffness[self._bands[0]]),
            object_half_width=float(m.geom_size[self._geom, 1]),
            object_offset=float(m.body_pos[self._body, 0] - self._base_pos[0]),
        )
