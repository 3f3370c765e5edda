"""Block: a Fetch gripper picks a fragile 2 kg block and lifts it to a goal (paper A.4).

``scape/Block-v0`` (task ``block``), built from gymnasium-robotics' Fetch pick-and-place model with
the paper's modifications. docs/block_env.md describes the model, observation, reward,
uncertainties and demonstrations.
"""
from __future__ import annotations

from scape.tasks import Task, demo_recorder, gym_maker, register_task

ENV_ID = "scape/Block-v0"

# The Block screen's configuration (docs/block_env.md, "What the toolkit trains"): 100
# demonstrations (the paper's 25: 0.83 / 0.76 / 0.69 on seeds 0-2, 100: 0.80 / 0.88 / 0.91)
# recorded at a held k = 0.4 k_max, TD3 under the paper's cloning, the cloning kept on the
# demonstrations (the regulator's switch lowered every run where it came); --paper: the paper's
# 25 augmented demonstrations, DDPG and regulator. Chip starts from it (scape.tasks.chip).
SCREEN_DEFAULTS = {"demo_stiffness": 0.4, "algorithm": "td3", "regulator": "never", "n_demos": 100}
# and the exported policy averaged over the last 40 % of the epochs: the actor's success swings by
# up to 0.3 from one kept epoch to the next, the average holds it (docs/block_env.md, "The
# exported policy").
BLOCK_DEFAULTS = {**SCREEN_DEFAULTS, "policy_average": 0.4}

register_task(
    Task(name="block", gym_id=ENV_ID, version="v0", sr_ref=0.65, k_max=250.0, steps=50_000,
         make=gym_maker(ENV_ID), record_demos=demo_recorder("scape.tasks.block.demos", 10),
         description="Fetch gripper, fragile pick-and-place",
         train_defaults=BLOCK_DEFAULTS),
    entry_point="scape.tasks.block.env:BlockEnv", max_episode_steps=50)
