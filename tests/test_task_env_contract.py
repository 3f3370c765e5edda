"""The contract every task env of ``scape/tasks/`` keeps (docs/tasks.md), checked on each of
them: a task added there is covered here without a line of test code."""
from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import scape  # noqa: F401
from scape.tasks import get_task, task_names
from scape.tasks.reward_info import MissingRewardInfo


def shipped_tasks() -> list[str]:
    """The tasks of ``scape/tasks/``: Gymnasium ids with an entry point there (other test modules
    register a toy task of their own)."""
    import gymnasium

    def entry_point(name: str) -> str:
        spec = gymnasium.registry.get(get_task(name).gym_id)
        return str(spec.entry_point) if spec is not None else ""
    return [name for name in task_names() if entry_point(name).startswith("scape.tasks.")]


TASKS = shipped_tasks()
CONTROLS = ["stiffness", "position"]
INFO_KEYS = ("is_success", "is_safe", "k", "k_lim", "k_max", "force_est", "force_true",
             "force_true_peak", "control_failure")


def make(name: str, control: str = "stiffness", **kwargs):
    return get_task(name).make(control, **kwargs)


def rollout(env, seed: int, steps: int, action_seed: int = 1):
    """Observations, rewards and infos of ``steps`` random actions from ``reset(seed=seed)``."""
    env.action_space.seed(action_seed)
    obs, _ = env.reset(seed=seed)
    observations, rewards, infos, goals = [obs["observation"]], [], [], []
    for _ in range(steps):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        observations.append(obs["observation"])
        rewards.append(reward)
        infos.append(info)
        goals.append((obs["achieved_goal"], obs["desired_goal"]))
    return np.array(observations), rewards, infos, goals


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("name", TASKS)
def test_check_env_passes(name, control):
    env = make(name, control)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("name", TASKS)
def test_labels_match_the_spaces_and_the_info_has_what_the_learner_reads(name, control):
    env = make(name, control)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    assert len(u.observation_labels) == obs["observation"].shape[0]
    assert len(u.action_labels) == env.action_space.shape[0]
    assert len(u.goal_labels) == obs["achieved_goal"].shape[0] == obs["desired_goal"].shape[0]
    info = env.step(env.action_space.sample())[-1]
    for key in INFO_KEYS + tuple(u.reward_info_keys):
        assert key in info, key
    if control == "position":
        assert info["k"] == info["k_lim"] == info["k_max"]


@pytest.mark.parametrize("name", TASKS)
def test_same_seed_same_episode_other_seed_other_episode(name):
    a, _, infos_a, _ = rollout(make(name), 3, 12)
    b, _, infos_b, _ = rollout(make(name), 3, 12)
    c, _, _, _ = rollout(make(name), 4, 12)
    np.testing.assert_array_equal(a, b)
    assert [i["control_failure"] for i in infos_a] == [i["control_failure"] for i in infos_b]
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("name", TASKS)
def test_compute_reward_is_vectorised_and_matches_step(name):
    env = make(name)
    u = env.unwrapped
    _, rewards, infos, goals = rollout(env, 1, 12)
    achieved, desired = (np.array(g) for g in zip(*goals))
    batch = {key: np.array([i[key] for i in infos]) for key in u.reward_info_keys}
    np.testing.assert_allclose(u.compute_reward(achieved, desired, batch), rewards, rtol=1e-12)
    listed = u.compute_reward(achieved, desired, np.array(infos, dtype=object))
    np.testing.assert_allclose(listed, rewards, rtol=1e-12)
    assert u.compute_reward(achieved[0], desired[0], infos[0]) == pytest.approx(rewards[0], rel=1e-12)
    # (batch, time) leading dimensions, as HER's relabelled batches come
    tiled = {key: np.stack([v, v]) for key, v in batch.items()}
    out = u.compute_reward(np.stack([achieved, achieved]), np.stack([desired, desired]), tiled)
    np.testing.assert_allclose(out, [rewards, rewards], rtol=1e-12)


@pytest.mark.parametrize("name", TASKS)
def test_empty_info_is_refused_with_the_setting_to_change(name):
    """Stable-Baselines3's HerReplayBuffer passes empty info dicts by default."""
    env = make(name)
    obs, _ = env.reset(seed=0)
    with pytest.raises(MissingRewardInfo, match="copy_info_dict=True"):
        env.unwrapped.compute_reward(obs["achieved_goal"][None], obs["desired_goal"][None],
                                     np.array([{}]))


@pytest.mark.parametrize("name", TASKS)
def test_bad_arguments_and_actions_are_one_line_value_errors(name):
    with pytest.raises(ValueError, match="control must be"):
        make(name, "torque")
    with pytest.raises(ValueError, match="render_mode must be"):
        make(name, render_mode="ansi")
    with pytest.raises(ValueError, match="fragility_threshold must be a finite number > 0"):
        make(name, fragility_threshold=-1.0)
    with pytest.raises(ValueError, match="force_weight must be a finite number >= 0"):
        make(name, force_weight=float("nan"))
    env = make(name)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    bad = np.zeros(n)
    bad[-1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(n - 1))
