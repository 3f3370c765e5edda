"""Gymnasium environments of SCAPE."""
from __future__ import annotations


def register_envs() -> None:
    """Register ``scape/NuFingers-v0`` with Gymnasium (idempotent)."""
    import gymnasium

    if "scape/NuFingers-v0" not in gymnasium.registry:
        gymnasium.register(
            id="scape/NuFingers-v0",
            entry_point="scape.envs.nufingers:NuFingersEnv",
            max_episode_steps=75,
        )
