"""The NuFingers task variants: the one without domain randomisation keeps the nominal object."""
from dataclasses import astuple

from scape.tasks import get_task
from scape.tasks.nufingers.randomisation import nominal_parameters


def _objects(task: str, seeds: range) -> list[tuple]:
    env = get_task(task).make("stiffness")
    try:
        out = []
        for seed in seeds:
            env.reset(seed=seed)
            out.append(astuple(env.unwrapped.object_parameters))
        return out
    finally:
        env.close()


def test_nodr_variant_resets_to_the_nominal_object_and_the_default_randomises():
    assert _objects("nufingers-nodr", range(3)) == [astuple(nominal_parameters())] * 3
    randomised = _objects("nufingers", range(3))
    assert len(set(randomised)) == 3


def test_nodr_variant_is_deployable_and_the_stiff_servo_is_not():
    from scape.tasks.nufingers import ROBOT_ENV_IDS

    assert get_task("nufingers-nodr").gym_id in ROBOT_ENV_IDS
    assert get_task("nufingers").gym_id in ROBOT_ENV_IDS
    assert get_task("nufingers-stiff").gym_id not in ROBOT_ENV_IDS
