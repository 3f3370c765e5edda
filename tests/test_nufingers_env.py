"""scape/NuFingers-v0: Gymnasium API, seeding, errors, episode isolation, uncertainties, reward."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import scape  # noqa: F401
from scape.tasks.nufingers.env import NuFingersEnv, nufingers_reward
from scape.tasks.uncertainties import CONTROL_FAILURE_PROBABILITY
from scape.tasks.nufingers.randomisation import DEFAULT_RANGES

OFF = {"observation_noise": False, "velocity_perturbation": False, "control_failure": False}


def make(**kwargs) -> gym.Env:
    return gym.make("scape/NuFingers-v0", **kwargs)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs["observation"]]
    infos = []
    for a in actions:
        obs, reward, _, _, info = env.step(a)
        out.append(obs["observation"])
        infos.append(info)
    return np.array(out), infos


def squeeze_and_turn(n, dim):
    """A grasp followed by a rotation: enough contact for kicks and forces to matter."""
    a = np.zeros((n, dim))
    a[:, 0] = -0.5
    a[5:, 1] = 1.0
    return a


@pytest.mark.parametrize("control, n_obs, n_act", [("stiffness", 15, 4), ("position", 13, 2)])
def test_spaces_and_episode_length(control, n_obs, n_act):
    env = make(control=control)
    obs, info = env.reset(seed=0)
    assert obs["observation"].shape == (n_obs,)
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (1,)
    assert env.action_space.shape == (n_act,)
    assert env.unwrapped.dt == pytest.approx(0.2)
    assert env.unwrapped.model.opt.timestep == pytest.approx(0.002)
    assert env.unwrapped.data.time == 0.0
    steps = 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        steps += 1
    assert steps == 75
    assert env.unwrapped.data.time == pytest.approx(75 * 0.2)
    assert info["force_est"].shape == (2,) and info["joint_motion"].shape == (4,)
    if control == "position":
        assert info["k"] == info["k_lim"] == info["k_max"] == 1.0


def test_first_observation_starts_at_rest():
    env = make()
    obs, info = env.reset(seed=3)
    o = obs["observation"]
    np.testing.assert_allclose(o[0:2], 10 * 0.04 - 1, atol=1e-9)  # l = L0/2 = 0.04 m
    np.testing.assert_allclose(o[2:4], 0.0, atol=1e-9)
    np.testing.assert_array_equal(o[7:13], 0.0)  # no force, no motion
    np.testing.assert_array_equal(o[13:15], 1.0)
    assert abs(env.unwrapped.goal) == pytest.approx(7 * math.pi / 32, abs=math.pi / 32 + 1e-12)
    assert info["force_true"] == 0.0


def test_no_state_leaks_across_episodes():
    actions = squeeze_and_turn(40, 4)
    fresh, _ = rollout(make(), 11, actions)
    env = make()
    rollout(env, 5, np.random.default_rng(1).uniform(-1, 1, size=(60, 4)))  # a messy episode first
    again, _ = rollout(env, 11, actions)
    np.testing.assert_array_equal(fresh, again)


def test_seeding_uses_no_global_rng():
    actions = squeeze_and_turn(10, 4)
    np.random.seed(0)
    a, _ = rollout(make(), 2, actions)
    np.random.seed(123)
    b, _ = rollout(make(), 2, actions)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "action, message",
    [
        (np.zeros(3), r"shape \(4,\)"),
        (np.zeros((1, 4)), r"shape \(4,\)"),
        (np.array([0.0, np.nan, 0.0, 0.0]), "finite"),
        (np.array([0.0, 0.0, np.inf, 0.0]), "finite"),
        ("left", "array"),
    ],
)
def test_bad_actions_raise_value_error(action, message):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_other_errors():
    with pytest.raises(ValueError, match="unknown uncertainties"):
        NuFingersEnv(uncertainties={"earthquake": True})
    with pytest.raises(ValueError, match="whole number"):
        NuFingersEnv(policy_dt=0.2011)
    with pytest.raises(RuntimeError, match="reset"):
        NuFingersEnv().step(np.zeros(4))


@pytest.mark.parametrize("argument, value", [
    ("success_threshold", 0.0), ("fragility_threshold", -4.5), ("fragility_threshold", np.inf),
    ("force_weight", -0.4), ("motion_weight", np.nan),
])
def test_reward_and_safety_numbers_out_of_range_are_refused_by_name(argument, value):
    with pytest.raises(ValueError, match=f"^{argument} must be a finite number"):
        NuFingersEnv(**{argument: value})


def test_out_of_range_actions_are_clipped():
    a, _ = rollout(make(), 4, np.full((5, 4), 7.0))
    b, _ = rollout(make(), 4, np.full((5, 4), 1.0))
    np.testing.assert_array_equal(a, b)


def test_observation_noise_is_uniform_002():
    env = make(uncertainties={"observation_noise": True, "velocity_perturbation": False, "control_failure": False})
    env.reset(seed=0)
    noise = []
    for _ in range(75):
        obs, _, _, _, info = env.step(env.action_space.sample())
        noise.append(obs["achieved_goal"][0] - info["object_angle"])
    noise = np.array(noise)
    assert np.all(np.abs(noise) <= 0.02) and noise.std() > 0.005
    env = make(uncertainties=False)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(env.action_space.sample())
    assert obs["achieved_goal"][0] == info["object_angle"]


def test_velocity_kicks_act_only_while_grasped():
    actions = squeeze_and_turn(30, 4)
    kicks = dict(OFF, velocity_perturbation=True)
    with_kicks, infos = rollout(make(uncertainties=kicks), 9, actions)
    without, _ = rollout(make(uncertainties=False), 9, actions)
    grasped = np.array([i["force_true"] > 0.1 for i in infos])
    assert grasped.any() and not grasped[0]
    first = int(np.argmax(grasped))  # kicks start on the step after the first grasped one
    np.testing.assert_array_equal(with_kicks[: first + 2], without[: first + 2])
    assert not np.allclose(with_kicks[first + 2 :, 6], without[first + 2 :, 6])


def test_control_failure_really_repeats_the_previous_action():
    env = make(uncertainties=dict(OFF, control_failure=True))
    env.reset(seed=1)
    law = env.unwrapped.action_law
    rng = np.random.default_rng(0)
    previous_increment, failures = 0.0, 0
    n = 400
    for t in range(n):
        if t % 75 == 0:
            env.reset(seed=t)
            previous_increment = 0.0
        # alternating signs keep the accumulator L away from its clip
        a = np.array([(-1) ** t * rng.uniform(0.1, 0.5), 0.0, 0.0, 0.0])
        before = law.L
        _, _, _, _, info = env.step(a)
        increment = law.L - before
        if info["control_failure"]:
            failures += 1
            assert increment == pytest.approx(previous_increment, abs=1e-15)
        else:
            assert increment == pytest.approx(a[0] / 50, abs=1e-15)
        previous_increment = increment
    assert 0.5 * CONTROL_FAILURE_PROBABILITY * n < failures < 2 * CONTROL_FAILURE_PROBABILITY * n


def test_domain_randomisation_changes_the_model_within_the_ranges():
    env = make()
    u = env.unwrapped
    seen = []
    for seed in range(20):
        env.reset(seed=seed)
        p = u.object_parameters
        seen.append((p.band_stiffness, p.object_half_width, p.object_offset))
        assert u.model.geom("object_block").size[1] == p.object_half_width
    seen = np.array(seen)
    for column, bounds in zip(seen.T, (DEFAULT_RANGES.band_stiffness, DEFAULT_RANGES.object_half_width,
                                      DEFAULT_RANGES.object_offset)):
        assert bounds[0] <= column.min() and column.max() <= bounds[1]
        assert column.std() > 0.15 * (bounds[1] - bounds[0])
    fixed = make(domain_randomisation=False)
    fixed.reset(seed=0)
    assert fixed.unwrapped.object_parameters.object_half_width == pytest.approx(0.02)


def test_goals_cover_both_signs():
    env = make()
    goals = []
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        goals.append(obs["desired_goal"][0])
    goals = np.abs(goals) * np.sign(goals)
    assert (np.array(goals) > 0).any() and (np.array(goals) < 0).any()
    assert np.all((np.abs(goals) >= 6 * math.pi / 32) & (np.abs(goals) <= 8 * math.pi / 32))


def test_the_reward_is_the_papers_with_its_numbers():
    """d = pi/16, alpha = 0.4 per N, 1 per rad of joint motion (paper A.2), also on goals HER
    relabels; tests/test_task_env_contract.py checks that compute_reward is what step returns."""
    rng = np.random.default_rng(0)
    achieved, desired = rng.uniform(-1.0, 1.0, (2, 3, 64, 1))
    info = {"force_est": rng.uniform(-3.0, 3.0, (3, 64, 2)),
            "joint_motion": rng.uniform(-0.2, 0.2, (3, 64, 4))}
    u = make().unwrapped
    np.testing.assert_allclose(u.compute_reward(achieved, desired, info),
                               nufingers_reward(achieved, desired, info["force_est"],
                                                info["joint_motion"], math.pi / 16, 0.4, 1.0),
                               rtol=1e-12)
    safety = (-0.4 * np.linalg.norm(info["force_est"], axis=-1)
              - np.linalg.norm(info["joint_motion"], axis=-1))
    np.testing.assert_allclose(u.compute_reward(achieved, achieved, info), safety, rtol=1e-12)


def test_authors_timing_option_runs():
    env = make(physics_timestep=0.01)
    assert env.unwrapped.n_control_cycles == 20
    env.reset(seed=0)
    for a in squeeze_and_turn(10, 4):
        obs, *_ = env.step(a)
    assert np.all(np.isfinite(obs["observation"]))


def test_render_rgb_array():  # headless: scape.rendering picks EGL or OSMesa (tests/test_rendering.py)
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()
