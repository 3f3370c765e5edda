"""NuFingers: two tendon-driven planar fingers rotate a sprung object to a goal angle (paper A.4).

Three tasks share the env: ``nufingers`` (``scape/NuFingers-v0``, the robot's series springs),
``nufingers-stiff`` (``scape/NuFingersStiffServo-v0``, a stiff-servo transmission as in the authors'
simulation) and ``nufingers-nodr`` (``scape/NuFingersNoRandomisation-v0``, the robot's springs and
the nominal object at every reset: the policy trained without domain randomisation of the transfer
experiment, docs/transfer.md). docs/nufingers_env.md describes the model, observation, reward and demonstrations.
"""
from __future__ import annotations

from scape.tasks import Task, demo_recorder, gym_maker, register_task

_ENTRY_POINT = "scape.tasks.nufingers.env:NuFingersEnv"
_T = 75  # 15 s at 0.2 s per step


# Policies of these envs run on the robot (scape-deploy, scape-transfer): its series springs.
ROBOT_ENV_IDS = ("scape/NuFingers-v0", "scape/NuFingersNoRandomisation-v0")

for _name, _gym_id, _transmission, _randomised, _description in (
    ("nufingers", "scape/NuFingers-v0", "series_spring", True, "NuFingers, series-elastic tendons"),
    ("nufingers-stiff", "scape/NuFingersStiffServo-v0", "stiff_servo", True,
     "NuFingers on a stiff-servo transmission (the authors' simulation)"),
    ("nufingers-nodr", "scape/NuFingersNoRandomisation-v0", "series_spring", False,
     "NuFingers without domain randomisation (the nominal object; for transfer studies)"),
):
    _kwargs = {} if _transmission == "series_spring" else {"transmission": _transmission}
    if not _randomised:
        _kwargs["domain_randomisation"] = False
    register_task(
        Task(name=_name, gym_id=_gym_id, version="v0", sr_ref=0.65, k_max=1.0, steps=100_000,
             make=gym_maker(_gym_id), record_demos=demo_recorder("scape.tasks.nufingers.demos", 10,
                                                      transmission=_transmission),
             description=_description, demo_env_kwargs={"transmission": _transmission}),
        entry_point=_ENTRY_POINT, max_episode_steps=_T, gym_kwargs=_kwargs)
