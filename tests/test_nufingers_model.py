"""The MuJoCo model of NuFingers agrees with the robot description (URDF via Pinocchio, YAML) and
domain randomisation edits it correctly in place."""
from __future__ import annotations

from dataclasses import astuple

import mujoco
import numpy as np
import pytest

import scape  # noqa: F401
from scape import _core
from scape.tasks.nufingers.env import ACTUATOR_NAMES, JOINT_NAMES
from scape.tasks.nufingers.randomisation import ObjectModelEditor, ObjectParameters
from scape.paths import sim_dir
from scape.tasks.nufingers.robot import controller_config, load_nufingers

TIPS = ("left_fingertip", "right_fingertip")


@pytest.fixture(scope="module")
def robot():
    return load_nufingers()


@pytest.fixture()
def model():
    return mujoco.MjModel.from_xml_path(str(sim_dir() / "nufingers.xml"))


def _set_q(model, data, q):
    for name, value in zip(JOINT_NAMES, q):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_forward(model, data)


def _random_q(rng, robot, n):
    return rng.uniform(robot.joint_lower, robot.joint_upper, size=(n, 4))


def test_fingertips_agree_with_pinocchio(model, robot):
    data = mujoco.MjData(model)
    kin = _core.FingerKinematics(str(robot.urdf_path))
    dofs = [model.joint(name).dofadr[0] for name in JOINT_NAMES]
    rng = np.random.default_rng(1)
    jacp = np.zeros((3, model.nv))
    for q in _random_q(rng, robot, 200):
        _set_q(model, data, q)
        tips = kin.tip_positions(q)
        jacobians = kin.tip_jacobians(q)
        for f, site in enumerate(TIPS):
            np.testing.assert_allclose(data.site(site).xpos, tips[f], rtol=0, atol=1e-9)
            mujoco.mj_jacSite(model, data, jacp, None, model.site(site).id)
            np.testing.assert_allclose(jacp[:, dofs], jacobians[f], rtol=0, atol=1e-9)


def test_joint_names_limits_and_inertia_match_the_urdf(model, robot):
    for i, name in enumerate(JOINT_NAMES):
        joint = model.joint(name)
        assert joint.limited[0]
        np.testing.assert_allclose(joint.range, [robot.joint_lower[i], robot.joint_upper[i]])
    for body, mass in (("left_link1", 0.0964), ("left_link2", 0.0740), ("right_link1", 0.0964),
                       ("right_link2", 0.0740)):
        assert model.body(body).mass[0] == pytest.approx(mass)


def test_tendon_routing_is_the_robots(model, robot):
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    dofs = [model.joint(name).dofadr[0] for name in JOINT_NAMES]
    routing = np.zeros((4, 4))
    routing[0:2, 0:2] = robot.routing[0]
    routing[2:4, 2:4] = robot.routing[1]
    tendons = [model.tendon(name).id for name in ACTUATOR_NAMES]
    for q in _random_q(rng, robot, 20):
        _set_q(model, data, q)
        np.testing.assert_allclose(data.ten_length[tendons], routing @ q, atol=1e-12)
        np.testing.assert_allclose(data.ten_J[tendons][:, dofs], routing, atol=1e-12)
        assert np.all(model.tendon_stiffness[tendons] == 0.0)  # the spring is in the actuator


def test_series_spring_force_is_tendon_stiffness_times_deflection(model, robot):
    """Tendon force = K_T (motor angle * Rm - tendon length), through the position actuators."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    actuators = [model.actuator(name).id for name in ACTUATOR_NAMES]
    tendons = [model.tendon(name).id for name in ACTUATOR_NAMES]
    rm = robot.motor_pulley_radius
    np.testing.assert_allclose(model.actuator_gear[actuators, 0], 1.0 / rm)
    np.testing.assert_allclose(model.actuator_ctrlrange[actuators], np.tile(robot.motor_limits, (4, 1)))
    for q in _random_q(rng, robot, 10):
        data.ctrl[actuators] = rng.uniform(-1.0, 1.0, size=4)
        _set_q(model, data, q)
        deflection = data.ctrl[actuators] * rm - data.ten_length[tendons]
        tendon_force = data.actuator_force[actuators] / rm  # actuator force is in motor units (N m)
        np.testing.assert_allclose(tendon_force, robot.tendon_stiffness * deflection, rtol=1e-9, atol=1e-12)


def _block_contacts(model, data):
    block = model.geom("object_block").id
    return [c for c in data.contact[: data.ncon] if block in (c.geom1, c.geom2)]


def test_resizing_the_object_keeps_collisions_right(model):
    """Grow the block at run time until it reaches the fingertips: the contacts appear at the new
    faces (stale bounding volumes would miss them) and the touch sensor sees them."""
    data = mujoco.MjData(model)
    editor = ObjectModelEditor(model)
    q = load_nufingers().initial_q  # tips about 45 mm from the object centre
    _set_q(model, data, q)
    tip_y = abs(data.site("right_fingertip").xpos[1])
    for half_width, touching in ((0.02, False), (tip_y + 0.001, True), (0.015, False), (tip_y + 0.002, True)):
        editor.apply(ObjectParameters(band_stiffness=50.0, object_half_width=half_width, object_offset=0.0))
        np.testing.assert_allclose(model.geom_aabb[model.geom("object_block").id, 3:], [0.01, half_width, 0.01])
        mujoco.mj_forward(model, data)
        contacts = _block_contacts(model, data)
        assert bool(contacts) == touching, half_width
        if touching:
            # penetration = how far the face passed the tip's collision surface
            assert min(c.dist for c in contacts) < -0.0005
            mujoco.mj_step(model, data)
            assert data.sensor("object_touch").data[0] > 0.0
            _set_q(model, data, q)


def test_offset_and_band_stiffness_are_applied(model):
    data = mujoco.MjData(model)
    editor = ObjectModelEditor(model)
    nominal = model.body("object_base").pos.copy()
    params = ObjectParameters(band_stiffness=12.5, object_half_width=0.018, object_offset=-0.004)
    editor.apply(params)
    np.testing.assert_allclose(astuple(editor.read()), astuple(params), rtol=0, atol=1e-15)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.body("object").xpos, nominal + [-0.004, 0.0, 0.0], atol=1e-15)
    assert model.tendon_stiffness[model.tendon("band_left").id] == 12.5
    assert model.tendon_stiffness[model.tendon("band_right").id] == 12.5
    # the bands hold the object at phi = 0 and pull it back from elsewhere
    data.qpos[model.joint("object_hinge").qposadr[0]] = 0.3
    mujoco.mj_forward(model, data)
    assert data.qfrc_passive[model.joint("object_hinge").dofadr[0]] < 0.0
    with pytest.raises(ValueError):
        editor.apply(ObjectParameters(band_stiffness=1.0, object_half_width=0.0, object_offset=0.0))


def test_simulation_steps_the_python_owned_model(model, robot):
    data = mujoco.MjData(model)
    config = controller_config(robot, dt=model.opt.timestep)
    controller = _core.StiffnessController(config)
    sim = _core.NuFingersSimulation(model, data, controller, motor_pulley_radius=robot.motor_pulley_radius)
    _set_q(model, data, robot.initial_q)
    x0 = np.asarray(controller.task_position)
    sim.step(np.array([0.03, 0.1, 0.03, 0.1]), 1.0, 1.0, 50)
    assert data.time == pytest.approx(50 * model.opt.timestep)
    assert sim.stats["cycles"] == 50 and sim.stats["controller_failures"] == 0
    assert not np.allclose(data.qpos[:4], robot.initial_q)  # Python sees the new state
    np.testing.assert_allclose(sim.last_command / robot.motor_pulley_radius,
                               np.clip(data.ctrl, -3, 3), rtol=0, atol=1e-12)
    assert x0.shape == (4,)
    with pytest.raises(ValueError, match="no joint named"):
        _core.NuFingersSimulation(model, data, controller, joint_names=["a", "b", "c", "d"])
    with pytest.raises(TypeError):
        _core.NuFingersSimulation(object(), data, controller)
