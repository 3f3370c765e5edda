"""Scripted demonstrations, their augmentation, the .npz schema and the replay guarantee."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import scape  # noqa: F401
from scape.cli.demos import main as demos_main
from scape.demos import augment_to_stiffness, load_demos, save_demos
from scape.tasks.nufingers.demos import record_demos
from scape.tasks.nufingers.env import ENV_ID


@pytest.fixture(scope="module")
def demos():
    return record_demos(n=25, seed=0)


def test_25_successful_position_demos(demos):
    assert len(demos) == 25
    assert demos.obs.shape == (25, 76, 13)
    assert demos.achieved_goal.shape == demos.desired_goal.shape == (25, 76, 1)
    assert demos.actions.shape == (25, 75, 2)
    assert demos.info["force_est"].shape == (25, 75, 2)
    assert demos.info["joint_motion"].shape == (25, 75, 4)
    assert demos.info["is_safe"].shape == demos.info["is_success"].shape == (25, 75)
    assert demos.info["is_success"][:, -1].all()
    assert np.all(np.abs(demos.actions) <= 1.0)
    meta = demos.metadata
    assert meta["env_id"] == ENV_ID and meta["control"] == "position" and meta["seed"] == 0
    assert meta["uncertainties"] == {"observation_noise": False, "velocity_perturbation": False,
                                     "control_failure": False}
    assert 25 <= meta["attempts"] <= 100
    # The script ignores fragility: the closing squeeze breaks the object in some episodes.
    assert not demos.info["is_safe"].all()


def test_save_and_load_round_trip(demos, tmp_path):
    path = save_demos(tmp_path / "d.npz", demos)
    loaded = load_demos(path)
    for key in ("obs", "achieved_goal", "desired_goal", "actions", "rewards", "episode_seed"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(demos, key))
    for key, value in demos.info.items():
        np.testing.assert_array_equal(loaded.info[key], value)
    assert loaded.metadata["env_id"] == ENV_ID and loaded.metadata["format_version"] == 1


def test_augmentation(demos):
    aug = augment_to_stiffness(demos)
    assert aug.obs.shape == (25, 76, 15) and aug.actions.shape == (25, 75, 4)
    np.testing.assert_array_equal(aug.obs[..., :13], demos.obs)
    np.testing.assert_array_equal(aug.obs[..., 13:], 1.0)
    np.testing.assert_array_equal(aug.actions[..., :2], demos.actions)
    np.testing.assert_array_equal(aug.actions[..., 2:], 0.0)
    assert aug.metadata["control"] == "stiffness"
    with pytest.raises(ValueError, match="position"):
        augment_to_stiffness(aug)


def _replay(aug, i, **env_kwargs):
    env = gym.make(ENV_ID, control="stiffness", **env_kwargs)
    obs, _ = env.reset(seed=int(aug.episode_seed[i]))
    states = [obs["observation"]]
    for a in aug.actions[i]:
        obs, *_ = env.step(a)
        states.append(obs["observation"])
    return np.array(states)


def test_augmented_actions_replay_to_the_same_states(demos):
    aug = augment_to_stiffness(demos)
    for i in range(len(aug)):
        np.testing.assert_array_equal(_replay(aug, i, uncertainties=False), aug.obs[i])


def test_replay_holds_with_uncertainties_on():
    demos = record_demos(n=3, seed=100, uncertainties=True, keep_failures=True)
    aug = augment_to_stiffness(demos)
    for i in range(len(aug)):
        np.testing.assert_array_equal(_replay(aug, i, uncertainties=True), aug.obs[i])


def test_cli_writes_demos(tmp_path, capsys):
    out = tmp_path / "demos.npz"
    assert demos_main(["--env", "nufingers", "--n", "2", "--out", str(out), "--augment"]) == 0
    loaded = load_demos(out)
    assert len(loaded) == 2 and loaded.metadata["control"] == "stiffness"
    assert "wrote 2" in capsys.readouterr().out


def test_demos_at_a_held_stiffness_hold_k_and_replay(tmp_path):
    """scape-demos --stiffness K: the script in stiffness control, k driven to K k_max and held."""
    out = tmp_path / "held.npz"
    assert demos_main(["--env", "nufingers-stiff", "--n", "2", "--stiffness", "0.004",
                       "--out", str(out)]) == 0
    held = load_demos(out)
    assert held.metadata["control"] == "stiffness" and held.metadata["held_stiffness"] == 0.004
    assert held.metadata["env_kwargs"]["transmission"] == "stiff_servo"
    assert held.obs.shape[-1] == 15 and held.actions.shape[-1] == 4
    k = held.obs[:, 10:, 13]   # k / k_max once the first steps have driven it down
    np.testing.assert_allclose(k, 0.004, atol=1e-9)
    np.testing.assert_array_equal(held.obs[:, :, 14], 1.0)   # k_lim stays at k_max
    assert held.info["is_safe"][:, 10:].all() and held.info["is_success"][:, -1].all()
    for i in range(len(held)):
        np.testing.assert_array_equal(
            _replay(held, i, uncertainties=False, transmission="stiff_servo"), held.obs[i])


@pytest.mark.parametrize("argv, message", [
    (["--stiffness", "0"], "argument --stiffness: must be found or a number in (0, 1]"),
    (["--stiffness", "1.5"], "argument --stiffness: must be found or a number in (0, 1]"),
    (["--stiffness", "0.1", "--augment"], "not allowed with argument"),
])
def test_cli_refuses_a_held_stiffness_out_of_range_or_with_augment(argv, message, tmp_path, capsys):
    assert demos_main(["--env", "nufingers", "--out", str(tmp_path / "d.npz"), *argv]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()
