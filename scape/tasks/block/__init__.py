"""Block: a Fetch gripper picks a fragile 2 kg block and lifts it to a goal (paper A.4).

``scape/Block-v0`` (task ``block``), built from gymnasium-robotics' Fetch pick-and-place model with
the paper's modifications. docs/block_env.md describes the model, observation, reward,
uncertainties and demonstrations.
"""
from __future__ import annotations

from scape.tasks import Task, demo_recorder, gym_maker, register_task

ENV_ID = "scape/Block-v0"

register_task(
    Task(name="block", gym_id=ENV_ID, version="v0", sr_ref=0.65, k_max=250.0, steps=50_000,
         make=gym_maker(ENV_ID), record_demos=demo_recorder("scape.tasks.block.demos", 10),
         description="Fetch gripper, fragile pick-and-place"),
    entry_point="scape.tasks.block.env:BlockEnv", max_episode_steps=50)
