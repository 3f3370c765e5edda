"""Property tests of the controller and the action law over random and extreme inputs (incl. NaN/inf)."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scape import _core
from scape.tasks.nufingers import robot as scape_robot

CONFIG = scape_robot.nufingers_controller_config()
LOWER = np.asarray(CONFIG.actuator_lower)
UPPER = np.asarray(CONFIG.actuator_upper)
Q0 = np.array([0.537, -1.72, -0.537, -1.72])

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
angles = st.floats(min_value=-4.0, max_value=4.0, allow_nan=False, allow_infinity=False)
tendons = st.floats(min_value=-0.2, max_value=0.2, allow_nan=False, allow_infinity=False)
vec4 = lambda elements: st.lists(elements, min_size=4, max_size=4).map(np.array)  # noqa: E731


def _check_invariants(ctrl, cmd):
    assert ctrl.k_lim_min - 1e-15 <= ctrl.k_lim <= ctrl.k_max
    assert 0.0 <= ctrl.k <= ctrl.k_lim
    assert cmd.shape == (4,)
    assert np.all(np.isfinite(cmd))
    assert np.all(cmd >= LOWER) and np.all(cmd <= UPPER)
    for name in ("task_position", "force_estimate", "task_stiffness", "desired_force", "joint_torque"):
        assert np.all(np.isfinite(getattr(ctrl, name))), name


@settings(max_examples=300, deadline=None)
@given(x_d=vec4(finite), k=finite, k_lim=finite, q=vec4(angles), a=vec4(tendons))
def test_finite_inputs_keep_every_limit(x_d, k, k_lim, q, a):
    ctrl = _core.StiffnessController(CONFIG)
    assert ctrl.set_setpoint(x_d, k, k_lim)
    cmd = ctrl.update(q, a)
    _check_invariants(ctrl, cmd)
    if not ctrl.faulted:
        assert ctrl.k == min(max(k, 0.0), ctrl.k_lim)
        assert ctrl.k_lim == min(max(k_lim, 1 / 25), 1.0)


@settings(max_examples=300, deadline=None)
@given(x_d=vec4(any_float), k=any_float, k_lim=any_float)
def test_any_setpoint_is_clamped_or_faults(x_d, k, k_lim):
    ctrl = _core.StiffnessController(CONFIG)
    good = ctrl.update(Q0, np.zeros(4))
    finite_input = bool(np.all(np.isfinite(x_d)) and math.isfinite(k) and math.isfinite(k_lim))
    try:
        accepted = ctrl.set_setpoint(x_d, k, k_lim)
    except ValueError:
        accepted = False
    assert accepted == finite_input
    assert ctrl.faulted == (not finite_input)
    cmd = ctrl.update(Q0, np.zeros(4))
    _check_invariants(ctrl, cmd)
    if not finite_input:
        np.testing.assert_array_equal(cmd, good)  # holds the last good command


@settings(max_examples=300, deadline=None)
@given(q=vec4(st.one_of(angles, any_float)), a=vec4(st.one_of(tendons, any_float)))
def test_any_measurement_gives_a_safe_command(q, a):
    ctrl = _core.StiffnessController(CONFIG)
    good = ctrl.update(Q0, np.zeros(4))
    ctrl.set_setpoint(ctrl.task_position + [-0.01, 0.1, -0.01, -0.1], 0.5, 0.7)
    cmd = ctrl.update(q, a)
    bad = not (np.all(np.isfinite(q)) and np.all(np.isfinite(a)))
    if bad:
        assert ctrl.faulted
        np.testing.assert_array_equal(cmd, good)
    _check_invariants(ctrl, cmd)


@settings(max_examples=100, deadline=None)
@given(steps=st.lists(st.tuples(vec4(finite), finite, finite, vec4(angles), vec4(tendons)), min_size=1, max_size=20))
def test_sequences_never_break_the_limits(steps):
    ctrl = _core.StiffnessController(CONFIG)
    for x_d, k, k_lim, q, a in steps:
        ctrl.set_setpoint(x_d, k, k_lim)
        _check_invariants(ctrl, ctrl.update(q, a))


@settings(max_examples=300, deadline=None)
@given(actions=st.lists(st.lists(st.floats(allow_nan=False, allow_infinity=True, width=64) | finite,
                                 min_size=4, max_size=4), min_size=1, max_size=60),
       k_max=st.sampled_from([1.0, 50.0, 250.0]))
def test_action_law_state_stays_bounded(actions, k_max):
    law = _core.ActionLaw(k_max)
    for action in actions:
        action = np.array(action)
        if not np.all(np.isfinite(action)):
            before = (law.L, law.theta, law.k, law.k_lim)
            try:
                law.apply(action)
                raise AssertionError("non-finite action accepted")
            except ValueError:
                pass
            assert (law.L, law.theta, law.k, law.k_lim) == before
            continue
        x_d, k, k_lim = law.apply(action)
        assert -0.16 <= law.L <= 0.16
        assert -math.pi / 3 <= law.theta <= math.pi / 3
        assert k_max / 25 <= k_lim <= k_max
        assert 0 <= k <= k_lim
        np.testing.assert_allclose(x_d, [law.L / 2, law.theta, law.L / 2, law.theta])


@settings(max_examples=200, deadline=None)
@given(action=st.lists(st.floats(min_value=-1e3, max_value=1e3), min_size=2, max_size=2))
def test_action_law_step_is_bounded(action):
    law = _core.ActionLaw(1.0)
    x_before = law.setpoint
    x_d, k, k_lim = law.apply(action)
    assert abs(x_d[0] - x_before[0]) <= 0.01 + 1e-15  # |dl| <= 0.02, x_d = L/2
    assert abs(x_d[1] - x_before[1]) <= math.pi / 60 + 1e-15
    assert k == k_lim == 1.0
