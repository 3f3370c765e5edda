"""Gymnasium environments of SCAPE."""
from __future__ import annotations


def register_envs() -> None:
    """Register ``scape/NuFingers-v0`` (the robot's series springs) and
    ``scape/NuFingersStiffServo-v0`` (stiff-servo transmission) with Gymnasium (idempotent)."""
    import gymnasium

    if "scape/NuFingers-v0" not in gymnasium.registry:
        gymnasium.register(
            id="scape/NuFingers-v0",
            entry_point="scape.envs.nufingers:NuFingersEnv",
            max_episode_steps=75,
        )
    if "scape/NuFingersStiffServo-v0" not in gymnasium.registry:
        gymnasium.register(
            id="scape/NuFingersStiffServo-v0",
            entry_point="scape.envs.nufingers:NuFingersEnv",
            max_episode_steps=75,
            kwargs={"transmission": "stiff_servo"},
        )
