"""Chip: a hand on a compliant wrist slides a fragile chip up a 45-degree incline (paper A.4).

``scape/Chip-v0`` (task ``chip``): gymnasium-robotics' Shadow hand changed into the authors' Chip
hand, the incline and the chip, built by ``scape.tasks.chip.model``. docs/chip_env.md describes the model, observation, reward,
uncertainties and demonstrations.
"""
from __future__ import annotations

from scape.tasks import Task, demo_recorder, gym_maker, register_task

ENV_ID = "scape/Chip-v0"

register_task(
    Task(name="chip", gym_id=ENV_ID, version="v2", sr_ref=0.85, k_max=50.0, steps=100_000,
         make=gym_maker(ENV_ID), record_demos=demo_recorder("scape.tasks.chip.demos", 20),
         description="compliant wrist, fragile chip slid up an incline"),
    entry_point="scape.tasks.chip.env:ChipEnv", max_episode_steps=50)
