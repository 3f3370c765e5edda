"""A real client of the envs: Stable-Baselines3's DDPG with its HerReplayBuffer, on every task.

SCAPE's safety penalty reads the per-step force estimate from ``info`` (HER never relabels it).
SB3's buffer passes empty info dicts unless ``copy_info_dict=True``; the env then says so in one
line instead of reading no force as zero force.
"""
from __future__ import annotations

import numpy as np
import pytest

import scape  # noqa: F401
from scape.tasks import get_task, task_names

sb3 = pytest.importorskip("stable_baselines3")
TASK_NAMES = ["nufingers", "block", "chip"]


def _model(env, **buffer_kwargs):
    from stable_baselines3 import DDPG, HerReplayBuffer

    return DDPG("MultiInputPolicy", env, learning_starts=100, batch_size=32, buffer_size=10_000,
                replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future",
                                          **buffer_kwargs),
                policy_kwargs=dict(net_arch=[32, 32]), seed=0, device="cpu", verbose=0)


@pytest.mark.parametrize("name", TASK_NAMES)
@pytest.mark.parametrize("control", ["stiffness", "position"])
def test_sb3_her_trains_with_info_dicts_copied(name, control):
    env = get_task(name).make(control)
    model = _model(env, copy_info_dict=True)
    model.learn(total_timesteps=200)
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action.astype(np.float32))


@pytest.mark.parametrize("name", TASK_NAMES)
def test_sb3_her_defaults_get_one_clear_message(name):
    from scape.tasks.reward_info import MissingRewardInfo

    env = get_task(name).make("stiffness")
    model = _model(env)
    with pytest.raises(MissingRewardInfo, match=r"replay_buffer_kwargs=dict\(copy_info_dict=True\)"):
        model.learn(total_timesteps=200)


def _arrays(step_output) -> list[np.ndarray]:
    obs, info = step_output[0], step_output[-1]
    return [v for part in (obs, info) for v in part.values() if isinstance(v, np.ndarray)]


@pytest.mark.parametrize("name", TASK_NAMES)
def test_what_step_returns_is_the_callers_own(name):
    """Replay buffers keep the arrays that step() returns: later steps must not change them."""
    env = get_task(name).make("stiffness")
    env.reset(seed=0)
    kept = _arrays(env.step(env.action_space.sample()))
    snapshot = [a.copy() for a in kept]
    data = env.unwrapped.data
    for _ in range(3):
        env.step(env.action_space.sample())
    for a, before in zip(kept, snapshot):
        np.testing.assert_array_equal(a, before)
        assert not any(np.shares_memory(a, getattr(data, f)) for f in ("qpos", "xpos", "site_xpos"))


def _default_her_model(algorithm: str, env):
    """SB3's DDPG or SAC with HerReplayBuffer at its default settings (no replay_buffer_kwargs)."""
    import stable_baselines3
    from stable_baselines3 import HerReplayBuffer

    return getattr(stable_baselines3, algorithm)(
        "MultiInputPolicy", env, learning_starts=100, batch_size=32, buffer_size=10_000,
        replay_buffer_class=HerReplayBuffer, policy_kwargs=dict(net_arch=[32, 32]), seed=0,
        device="cpu", verbose=0)


@pytest.mark.parametrize("algorithm", ["DDPG", "SAC"])
@pytest.mark.parametrize("name", [n for n in task_names()          # every task of scape/tasks,
                                  if get_task(n).gym_id.startswith("scape/")])  # not a test's
def test_sb3_her_defaults_work_with_the_force_in_the_goal(name, algorithm):
    """Every env's force-in-goal layout (``goal_includes_force=True``, Block's as the authors'):
    the reward is a function of (achieved, desired) alone, so SB3's HerReplayBuffer trains with
    its default settings (it keeps no info), and the reward it recomputes is the one step()
    returned, also for goals HER relabels."""
    env = get_task(name).make("stiffness", goal_includes_force=True)
    model = _default_her_model(algorithm, env)
    model.learn(total_timesteps=200)
    obs, _ = env.reset(seed=3)
    rewards, goals = [], []
    for _ in range(5):
        obs, reward, _, _, _ = env.step(env.action_space.sample())
        rewards.append(reward)
        goals.append(obs["achieved_goal"])
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape
    assert obs["achieved_goal"].shape[0] > 1              # the force is in the goal
    recomputed = env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})
    assert recomputed == pytest.approx(reward)
    relabelled = env.unwrapped.compute_reward(np.stack(goals[:-1]), np.stack(goals[1:]), {})
    assert relabelled.shape == (4,) and np.all(np.isfinite(relabelled))
