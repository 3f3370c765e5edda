"""The joint-space stiffness controller (identity task map) from Python: the limits, the command, the
force estimate and its filter, the incremental stiffness command, and a MuJoCo slide pressing a wall."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from scape import _core

KA = 250.0  # position-actuator kp = series stiffness (N/m)
DT = 0.002
TAU = 0.05


def gripper_config(**overrides):
    args = dict(series_stiffness=[KA, KA], joint_lower=[0.0, 0.0], joint_upper=[0.05, 0.05],
                actuator_lower=[-1.0, -1.0], actuator_upper=[1.0, 1.0], k_max=KA, k_lim_min=10.0,
                dt=DT, force_filter_tau=TAU)
    args.update(overrides)
    return _core.ControllerConfig.joint_space(**args)


@pytest.fixture()
def ctrl():
    return _core.StiffnessController(gripper_config())


def test_config_and_sizes(ctrl):
    cfg = gripper_config()
    assert cfg.task_map == "joint_identity" and cfg.size == 2
    assert cfg.routing.shape == (2, 1, 1) and cfg.k_lim_min == 10.0
    assert list(cfg.grasp) == [True, True]
    assert ctrl.size == 2 and ctrl.k_max == KA and ctrl.k_lim_min == 10.0
    default_floor = _core.StiffnessController(gripper_config(k_lim_min=None))
    assert default_floor.k_lim_min == KA / 25
    cmd = ctrl.update([0.01, 0.02], [0.01, 0.02])
    assert cmd.shape == (2,)
    np.testing.assert_array_equal(ctrl.task_position, [0.01, 0.02])
    np.testing.assert_array_equal(ctrl.passive_task_stiffness, [KA, KA])
    assert ctrl.task_jacobian.shape == (2, 1, 1)
    np.testing.assert_array_equal(ctrl.task_jacobian[:, 0, 0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"x_d must have shape \(2,\)"):
        ctrl.set_setpoint(np.zeros(4), 1.0, 1.0)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\)"):
        ctrl.update(np.zeros(3), np.zeros(2))


def test_bad_joint_space_configs():
    with pytest.raises(ValueError, match="k_lim_min"):
        _core.StiffnessController(gripper_config(k_lim_min=300.0))
    with pytest.raises(ValueError, match="k_lim_min"):
        _core.StiffnessController(gripper_config(k_lim_min=0.0))
    with pytest.raises(ValueError, match="series_stiffness"):
        _core.StiffnessController(gripper_config(series_stiffness=[KA, -1.0]))
    with pytest.raises(ValueError, match=r"joint_upper must have shape \(2,\)"):
        gripper_config(joint_upper=[0.05])
    with pytest.raises(ValueError, match="grasp"):
        gripper_config(grasp=[True])


@pytest.mark.parametrize(
    "k, k_lim, expected",
    [
        (300.0, 400.0, (250.0, 250.0)),   # k_lim > k_max, k > k_lim
        (200.0, 100.0, (100.0, 100.0)),   # k > k_lim
        (5.0, 1.0, (5.0, 10.0)),          # k_lim < k_lim_min
        (-3.0, 50.0, (0.0, 50.0)),        # k < 0
        (40.0, 60.0, (40.0, 60.0)),       # inside
    ],
)
def test_limits_whatever_the_caller_sends(ctrl, k, k_lim, expected):
    assert ctrl.set_setpoint(np.array([0.01, 0.01]), k, k_lim)
    assert (ctrl.k, ctrl.k_lim) == expected
    assert _core.StiffnessLimits(KA, 10.0).clamp(k, k_lim) == expected


@pytest.mark.parametrize("bad", [(np.array([math.nan, 0.0]), 1.0, 1.0), (np.zeros(2), math.inf, 1.0),
                                 (np.zeros(2), 1.0, math.nan)])
def test_non_finite_setpoint_refused(ctrl, bad):
    with pytest.raises(ValueError, match="finite"):
        ctrl.set_setpoint(*bad)
    assert ctrl.faulted
    assert not ctrl.set_setpoint(np.zeros(2), 1.0, 1.0)  # latched
    ctrl.reset()
    assert not ctrl.faulted


def test_non_finite_measurement_faults_and_holds(ctrl):
    good = ctrl.update([0.01, 0.02], [0.01, 0.02])
    held = ctrl.update([math.nan, 0.02], [0.01, 0.02])
    assert ctrl.faulted
    np.testing.assert_array_equal(held, good)


def test_command_is_scaled_position_control(ctrl):
    q = np.array([0.02, 0.03])
    x_d = np.array([0.01, 0.045])
    for k in (0.0, 25.0, 100.0, 250.0):
        ctrl.set_setpoint(x_d, k, KA)
        cmd = ctrl.update(q, q)
        np.testing.assert_allclose(cmd, q + k / KA * (x_d - q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(ctrl.task_stiffness, [k, k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ctrl.desired_force, k * (x_d - q), rtol=0, atol=1e-12)
        assert not ctrl.saturated
    np.testing.assert_allclose(cmd, x_d, atol=1e-15)  # k = k_max: plain position control


def test_command_is_clamped_outside_the_actuator_range(ctrl):
    q = np.array([0.02, 0.03])
    ctrl.set_setpoint(np.array([5.0, -5.0]), KA, KA)
    cmd = ctrl.update(q, q)
    np.testing.assert_array_equal(cmd, [1.0, -1.0])
    assert ctrl.saturated


def test_joint_limit_rule_drops_outward_torque(ctrl):
    q = np.array([0.05, 0.0])  # finger 0 at its upper, finger 1 at its lower limit
    ctrl.set_setpoint(np.array([0.2, -0.2]), KA, KA)
    cmd = ctrl.update(q, q)
    np.testing.assert_array_equal(cmd, q)
    assert ctrl.joint_limited
    ctrl.set_setpoint(np.array([0.04, 0.01]), KA, KA)  # back inside: kept
    np.testing.assert_allclose(ctrl.update(q, q), [0.04, 0.01], atol=1e-15)
    assert not ctrl.joint_limited


def test_force_estimate_follows_the_exact_low_pass_step():
    ctrl = _core.StiffnessController(gripper_config())
    q = np.array([0.01, 0.02])
    a = np.array([0.004, 0.015])  # actuators behind / ahead of the joints
    raw = KA * (a - q)
    for n in range(1, 301):
        ctrl.update(q, a)
        np.testing.assert_allclose(ctrl.force_estimate_raw, raw, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ctrl.force_estimate, raw * (1.0 - math.exp(-n * DT / TAU)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ctrl.force_estimate, raw, rtol=1e-5)  # settled after 12 tau
    assert ctrl.force_estimate[0] < 0  # squeezing towards q = 0 reads negative


def test_stiffness_command():
    cmd = _core.StiffnessCommand(k_max=KA, k_lim_min=10.0)
    assert (cmd.k, cmd.k_lim) == (KA, KA)
    k, k_lim = cmd.apply(-0.5, -1.0)  # k_lim first: 250 - 50 = 200; then k: 250 - 25 -> clamp 200
    assert (k, k_lim) == (200.0, 200.0) == (cmd.k, cmd.k_lim)
    for _ in range(30):
        k, k_lim = cmd.apply(-5.0, -5.0)  # clipped to -1
    assert (k, k_lim) == (0.0, 10.0)
    k, k_lim = cmd.apply(1.0, 0.0)
    assert (k, k_lim) == (10.0, 10.0)
    with pytest.raises(ValueError, match="finite"):
        cmd.apply(math.nan, 0.0)
    assert (cmd.k, cmd.k_lim) == (10.0, 10.0)
    cmd.reset()
    assert (cmd.k, cmd.k_lim) == (KA, KA)
    assert _core.StiffnessCommand(k_max=KA).k_lim_min == KA / 25
    with pytest.raises(ValueError):
        _core.StiffnessCommand(k_max=KA, k_lim_min=KA + 1)


WALL_MJCF = """
<mujoco>
  <option timestep="0.002" gravity="0 0 0"/>
  <worldbody>
    <geom name="wall" type="box" pos="-0.025 0 0" size="0.005 0.05 0.05"/>
    <body name="finger">
      <joint name="slide" type="slide" axis="1 0 0" range="-0.05 0.05" damping="2"/>
      <geom name="pad" type="box" size="0.005 0.02 0.02" mass="0.05"/>
    </body>
  </worldbody>
  <actuator>
    <position name="servo" joint="slide" kp="250" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""
WALL_Q = -0.015  # the pad touches the wall at q = -0.015


def wall_simulation():
    model = mujoco.MjModel.from_xml_string(WALL_MJCF)
    data = mujoco.MjData(model)
    cfg = _core.ControllerConfig.joint_space(series_stiffness=[KA], joint_lower=[-0.05], joint_upper=[0.05],
                                            actuator_lower=[-1.0], actuator_upper=[1.0], k_max=KA,
                                            dt=model.opt.timestep, force_filter_tau=TAU)
    ctrl = _core.StiffnessController(cfg)
    sim = _core.MujocoSimulation(model, data, ctrl, joint_names=["slide"], actuator_names=["servo"],
                                 actuator_scale=1.0, physics_steps_per_cycle=1, force_sensor="",
                                 force_filter_tau=TAU, kinematics_after_step=False)
    return model, data, ctrl, sim


def contact_normal_force(model, data):
    total = 0.0
    frame = np.zeros(6)
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, frame)
        total += frame[0]
    return total


@pytest.mark.parametrize("k", [50.0, 120.0, 250.0])
def test_slide_pressing_a_wall(k):
    model, data, ctrl, sim = wall_simulation()
    x_d = np.array([-0.03])  # 15 mm into the wall
    good = sim.step(x_d, k, KA, 1000)  # 2 s
    assert good == 1000
    stats = sim.stats()
    assert stats["cycles"] == 1000 and stats["controller_failures"] == 0
    x = float(sim.last_q[0])
    assert x < WALL_Q + 1e-3  # in contact
    expected = k * (x_d[0] - x)  # N, negative: pushing towards -x
    mujoco.mj_forward(model, data)
    assert contact_normal_force(model, data) == pytest.approx(-expected, rel=0.02)
    # The estimate K_a (a - q) is MuJoCo's actuator force, filtered and settled.
    assert ctrl.force_estimate[0] == pytest.approx(data.actuator_force[0], rel=0.01)
    assert ctrl.force_estimate[0] == pytest.approx(expected, rel=0.02)
    np.testing.assert_allclose(sim.last_command, data.ctrl, atol=1e-15)
    sim.reset_stats()
    assert sim.stats()["cycles"] == 0
    sim.run(10)
    assert sim.stats()["cycles"] == 10
    sim.reset_force_filter(0.0)
    assert sim.force_true == 0.0 and sim.force_true_peak == 0.0


def test_simulation_size_mismatch_and_bad_names():
    model, data, ctrl, _ = wall_simulation()
    with pytest.raises(ValueError, match="joint"):
        _core.MujocoSimulation(model, data, ctrl, joint_names=["nope"], actuator_names=["servo"])
    two = _core.StiffnessController(gripper_config())
    with pytest.raises(ValueError, match="size"):
        _core.MujocoSimulation(model, data, two, joint_names=["slide"], actuator_names=["servo"])
