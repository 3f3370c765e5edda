"""The controller's Python face: shapes, units, errors, the YAML config and agreement with C++ defaults."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scape import _core
from scape.tasks.nufingers import robot as scape_robot

Q0 = np.array([0.537, -1.72, -0.537, -1.72])


@pytest.fixture()
def description():
    return scape_robot.load_nufingers()


@pytest.fixture()
def controller():
    return _core.StiffnessController(scape_robot.nufingers_controller_config())


def test_yaml_matches_builtin_config(description):
    yaml_config = scape_robot.controller_config(description)
    builtin = _core.nufingers_config(str(description.urdf_path))
    for name in ("routing", "series_stiffness", "joint_lower", "joint_upper", "actuator_lower",
                 "actuator_upper", "object_centre", "grasp_axes", "task_damping"):
        np.testing.assert_allclose(getattr(yaml_config, name), getattr(builtin, name), rtol=0, atol=1e-15,
                                   err_msg=name)
    assert yaml_config.k_max == builtin.k_max == 1.0
    assert list(yaml_config.tip_frames) == ["left_fingertip", "right_fingertip"]
    assert description.motor_pulley_radius == 0.0285
    np.testing.assert_allclose(description.actuator_upper, 3 * 0.0285)
    np.testing.assert_allclose(description.initial_q, Q0)


def test_update_shapes_and_state(controller):
    cmd = controller.update(Q0, np.zeros(4))
    assert cmd.shape == (4,) and cmd.dtype == np.float64
    for name in ("task_position", "force_estimate", "force_estimate_raw", "task_stiffness",
                 "passive_task_stiffness", "desired_force", "joint_torque", "actuator_command", "setpoint"):
        value = getattr(controller, name)
        assert value.shape == (4,), name
        assert np.all(np.isfinite(value)), name
    assert controller.task_jacobian.shape == (2, 2, 2)
    assert controller.k == controller.k_lim == controller.k_max == 1.0
    assert controller.k_lim_min == pytest.approx(1 / 25)
    assert not controller.faulted and controller.fault == "none"
    assert not controller.saturated
    # Mirror-symmetric pose: equal radii, opposite thetas (both measured counter-clockwise).
    x = controller.task_position
    assert x[0] == pytest.approx(x[2], abs=1e-12)
    assert x[1] == pytest.approx(-x[3], abs=1e-12)
    np.testing.assert_allclose(controller.passive_task_stiffness, [43.22, 0.1152, 43.22, 0.1152], rtol=2e-3)


def test_setpoint_clamping_and_radial_scaling(controller):
    controller.update(Q0, np.zeros(4))
    x = controller.task_position
    assert controller.set_setpoint(x + np.array([-0.01, 0.0, -0.01, 0.0]), 3.0, 0.5)
    assert controller.k_lim == 0.5 and controller.k == 0.5
    controller.update(Q0, np.zeros(4))
    passive = controller.passive_task_stiffness
    np.testing.assert_allclose(controller.task_stiffness, passive * [0.5, 1, 0.5, 1], rtol=1e-12)
    np.testing.assert_allclose(controller.desired_force, [-0.005 * passive[0], 0, -0.005 * passive[2], 0],
                               rtol=1e-9, atol=1e-15)
    assert controller.set_setpoint(x, 0.2, 0.0)
    assert controller.k_lim == pytest.approx(1 / 25) and controller.k == pytest.approx(1 / 25)


def test_spring_deflection_reproduces_desired_force():
    config = scape_robot.nufingers_controller_config(force_filter_tau=0.0)
    controller = _core.StiffnessController(config)
    controller.update(Q0, np.zeros(4))
    controller.set_setpoint(controller.task_position + [-0.005, 0.05, -0.003, -0.04], 0.6, 0.8)
    cmd = controller.update(Q0, np.zeros(4))
    controller.update(Q0, cmd)
    np.testing.assert_allclose(controller.force_estimate_raw, controller.desired_force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(controller.force_estimate, controller.force_estimate_raw)


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros(5), np.zeros((2, 2)), 1.0])
def test_update_shape_errors(controller, bad):
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        controller.update(bad, np.zeros(4))
    with pytest.raises(ValueError, match=r"actuator_pos must have shape \(4,\)"):
        controller.update(Q0, bad)
    with pytest.raises(ValueError, match=r"x_d must have shape \(4,\)"):
        controller.set_setpoint(bad, 1.0, 1.0)


def test_update_rejects_non_numbers(controller):
    with pytest.raises((ValueError, TypeError)):
        controller.update(["a", "b", "c", "d"], np.zeros(4))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_setpoint_raises_and_faults(controller, bad):
    good = controller.update(Q0, np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        controller.set_setpoint(np.array([0.04, bad, 0.04, 0.0]), 1.0, 1.0)
    assert controller.faulted and "set-point" in controller.fault
    np.testing.assert_array_equal(controller.update(Q0 + 0.1, np.zeros(4)), good)
    assert controller.set_setpoint(np.zeros(4), 1.0, 1.0) is False  # latched
    controller.reset()
    assert not controller.faulted
    with pytest.raises(ValueError):
        controller.set_setpoint(np.zeros(4), bad, 1.0)
    controller.reset()
    with pytest.raises(ValueError):
        controller.set_setpoint(np.zeros(4), 1.0, bad)


def test_non_finite_measurement_faults_and_holds(controller):
    good = controller.update(Q0, np.zeros(4))
    held = controller.update(np.array([np.nan, 0, 0, 0]), np.zeros(4))
    np.testing.assert_array_equal(held, good)
    assert controller.faulted and "measurement" in controller.fault


def test_finger_kinematics_shapes_and_errors(description):
    kin = _core.FingerKinematics(str(description.urdf_path))
    p = kin.tip_positions(Q0)
    j = kin.tip_jacobians(Q0)
    assert p.shape == (2, 3) and j.shape == (2, 3, 4)
    np.testing.assert_allclose(p[:, 2], 0.0434)
    np.testing.assert_array_equal(j[0, :, 2:], 0.0)  # left tip does not depend on the right joints
    np.testing.assert_array_equal(j[1, :, :2], 0.0)
    # Jacobian against central differences of the positions.
    h = 1e-6
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        numeric = (kin.tip_positions(Q0 + dq) - kin.tip_positions(Q0 - dq)) / (2 * h)
        np.testing.assert_allclose(j[:, :, i], numeric, atol=1e-9)
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        kin.tip_positions(np.zeros(2))
    with pytest.raises(RuntimeError, match="cannot load URDF"):
        _core.FingerKinematics("/nonexistent.urdf")
    with pytest.raises(RuntimeError, match="no frame"):
        _core.FingerKinematics(str(description.urdf_path), tip_frames=["left_fingertip", "nope"])


def test_action_law_binding():
    law = _core.ActionLaw(1.0)
    assert law.L == 0.08 and law.theta == 0 and law.k == law.k_lim == 1.0
    x_d, k, k_lim = law.apply(np.array([-1.0, 1.0, -1.0, -1.0]))
    assert x_d.shape == (4,)
    np.testing.assert_allclose(x_d, [0.03, 0.05, 0.03, 0.05])
    assert k_lim == pytest.approx(0.8) and k == pytest.approx(0.8)
    x_d, k, k_lim = law.apply([0.0, 0.0])
    assert k == k_lim == 1.0
    np.testing.assert_allclose(law.setpoint, x_d)
    with pytest.raises(ValueError, match=r"shape \(2,\) or \(4,\)"):
        law.apply(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        law.apply([np.nan, 0.0])
    law.reset()
    assert law.L == 0.08


def test_config_field_shape_errors():
    config = scape_robot.nufingers_controller_config()
    with pytest.raises(ValueError, match=r"series_stiffness must have shape \(4,\)"):
        config.series_stiffness = np.ones(3)
    with pytest.raises(ValueError, match=r"routing must have shape \(2, 2, 2\)"):
        config.routing = np.eye(2)
    with pytest.raises(ValueError, match="grasp_axes"):
        config.grasp_axes = np.ones(2)
    bad = scape_robot.nufingers_controller_config()
    bad.series_stiffness = np.array([1400.0, -1.0, 1400.0, 1400.0])
    with pytest.raises(ValueError, match="series_stiffness"):
        _core.StiffnessController(bad)


def test_timing_helper(controller):
    seconds = _core.time_controller_update(controller, Q0, np.zeros(4), 1000)
    assert 0 < seconds < 1e-3
    with pytest.raises(ValueError):
        _core.time_controller_update(controller, Q0, np.zeros(4), 0)


def _write_yaml(tmp_path, text):
    (tmp_path / "nufingers.urdf").write_text((scape_robot.hardware_dir() / "nufingers.urdf").read_text())
    path = tmp_path / "nufingers.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("tendon_stiffness: [1400.0, 1400.0, 1400.0, 1400.0]", "tendon_stiffness: [1400.0, 1400.0]", "tendon_stiffness"),
        ("tendon_stiffness: [1400.0, 1400.0, 1400.0, 1400.0]", "tendon_stiffness: [1400.0, 0.0, 1400.0, 1400.0]", "tendon_stiffness"),
        ("joint_pulley_radius: 0.01575", "joint_pulley_radius: -1", "joint_pulley_radius"),
        ("motor_pulley_radius: 0.0285", "", "motor_pulley_radius"),
        ("  right: [[1.0, 0.0], [-1.0, 1.0]]", "  right: [[1.0, 1.0], [1.0, 1.0]]", "tendon_routing.right"),
        ("  left: [0.0, -1.0]", "  left: [0.0, -2.0]", "grasp_axes"),
        ("urdf: nufingers.urdf", "urdf: missing.urdf", "urdf"),
        ("k_max: 1.0", "k_max: .nan", "k_max"),
        ("  upper: [1.5, 0.0, 1.5, 0.0]", "  upper: [1.5, -3.0, 1.5, 0.0]", "joint_limits"),
    ],
)
def test_bad_yaml_names_the_key(tmp_path, old, new, key):
    text = (scape_robot.hardware_dir() / "nufingers.yaml").read_text()
    assert old in text
    path = _write_yaml(tmp_path, text.replace(old, new))
    with pytest.raises(scape_robot.RobotConfigError, match=f"'{key}"):
        scape_robot.load_nufingers(path)


def test_missing_yaml_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        scape_robot.load_nufingers(tmp_path / "none.yaml")


def test_the_default_config_is_joint_space_with_no_robot_in_it():
    config = _core.ControllerConfig()
    assert config.task_map == "joint_identity" and config.size == 0 and config.urdf_path == ""
    with pytest.raises(ValueError, match="series_stiffness"):
        _core.StiffnessController(config)  # a robot fills it in first
    assert scape_robot.nufingers_controller_config().task_map == "polar_fingertips"
