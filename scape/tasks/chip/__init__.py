"""Chip: a hand on a compliant wrist slides a fragile chip up a 45-degree incline (paper A.4).

``scape/Chip-v0`` (task ``chip``): gymnasium-robotics' Shadow hand changed into the authors' Chip
hand, the incline and the chip, built by ``scape.tasks.chip.model``. docs/chip_env.md describes the model, observation, reward,
uncertainties and demonstrations.
"""
from __future__ import annotations

from scape.tasks import Task, demo_recorder, gym_maker, register_task
from scape.tasks.block import SCREEN_DEFAULTS

ENV_ID = "scape/Chip-v0"

# Block's screen configuration (100 demonstrations included), and a Q-filter that acts only where
# its critic's preference for pi(s) exceeds the critic's own error: SCAPE on seeds 0-2 ends at
# 0.35 / 0.14 / 0.35 with the plain filter and the paper's 25 demonstrations, 0.71 / 0.95 / 0.81
# with the margin and 25, 0.94 / 0.96 / 0.98 with the margin and 100 (docs/chip_env.md, "What
# the toolkit trains").
CHIP_DEFAULTS = {**SCREEN_DEFAULTS, "filter_margin": "td-error"}

register_task(
    Task(name="chip", gym_id=ENV_ID, version="v2", sr_ref=0.85, k_max=50.0, steps=100_000,
         make=gym_maker(ENV_ID), record_demos=demo_recorder("scape.tasks.chip.demos", 20),
         description="compliant wrist, fragile chip slid up an incline",
         train_defaults=CHIP_DEFAULTS),
    entry_point="scape.tasks.chip.env:ChipEnv", max_episode_steps=50)
