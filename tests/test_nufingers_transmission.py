"""The two transmissions of NuFingers: the robot's series springs and the stiff servo."""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import scape  # noqa: F401
from scape.tasks.nufingers.env import ACTUATOR_NAMES, SERVO_KD, SERVO_KP, NuFingersEnv
from scape.learner.demo_data import DemoError, load_for_training
from scape.demos import save_demos
from scape.tasks import get_task
from scape.tasks.nufingers.demos import record_demos

RM = 0.0285


def _squeeze(env: NuFingersEnv, closing_steps: int = 10, steps: int = 30) -> tuple[float, float]:
    """Close radially, then hold: (final ground-truth force, summed radial force estimate), N."""
    env.reset(seed=0)
    for t in range(steps):
        _, _, _, _, info = env.step(np.array([-0.3 if t < closing_steps else 0.0, 0.0]))
    return info["force_true"], float(np.abs(info["force_est"]).sum())


def test_actuators_are_the_transmission_of_the_robot_description():
    spring = NuFingersEnv(control="position", transmission="series_spring")
    servo = NuFingersEnv(control="position", transmission="stiff_servo")
    for name in ACTUATOR_NAMES:
        a = spring.model.actuator(name)
        assert a.gainprm[0] == pytest.approx(1400.0 * RM**2) and a.biasprm[2] == 0.0
        b = servo.model.actuator(name)
        # ctrl is the motor angle: the motor loop's own gains (N m/rad, N m s/rad)
        assert b.gainprm[0] == pytest.approx(SERVO_KP) and b.biasprm[1] == pytest.approx(-SERVO_KP)
        assert b.biasprm[2] == pytest.approx(-SERVO_KD)
    assert spring.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert servo.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # the controller is told the stiffness it drives, so the force estimate stays right
    np.testing.assert_allclose(servo.controller_config.series_stiffness, SERVO_KP / RM**2)
    np.testing.assert_allclose(spring.controller_config.series_stiffness, 1400.0)


def test_the_same_squeeze_is_far_harder_on_the_stiff_servo_and_the_estimate_follows():
    kw = dict(control="position", uncertainties=False, domain_randomisation=False)
    true_spring, est_spring = _squeeze(NuFingersEnv(transmission="series_spring", **kw))
    true_servo, est_servo = _squeeze(NuFingersEnv(transmission="stiff_servo", **kw))
    assert 0.1 < true_spring < 4.5            # the spring: below the fragility threshold
    assert true_servo > 20.0 * true_spring     # the stiff servo: the object breaks
    for true, est in ((true_spring, est_spring), (true_servo, est_servo)):
        assert est == pytest.approx(true, rel=0.1)


def test_stiff_servo_survives_the_scripted_crushing_demos():
    demos = record_demos(n=2, seed=0, transmission="stiff_servo", max_attempts=40)
    assert np.all(np.isfinite(demos.obs))
    assert demos.info["is_safe"].mean() < 0.5   # position demos with no regard for fragility


def test_registered_id_and_bad_transmission():
    env = gym.make("scape/NuFingersStiffServo-v0")
    assert env.unwrapped.transmission == "stiff_servo"
    env.close()
    with pytest.raises(ValueError, match="transmission must be one of"):
        NuFingersEnv(transmission="rigid")


def test_demos_of_the_other_transmission_are_refused(tmp_path):
    path = save_demos(tmp_path / "spring.npz", record_demos(n=1, seed=0))
    spring = get_task("nufingers").demo_env_kwargs
    load_for_training(path, augment=True, required_env_kwargs=spring)
    with pytest.raises(DemoError, match="transmission='series_spring'"):
        load_for_training(path, augment=True,
                          required_env_kwargs=get_task("nufingers-stiff").demo_env_kwargs)
