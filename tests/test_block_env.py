"""scape/Block-v0: the modified Fetch model, the env contract, uncertainties, demos and the reward."""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import scape  # noqa: F401  (registers the environments)
from scape.demos import augment_to_stiffness, load_demos
from scape.tasks.block import model as block_model
from scape.tasks.block.demos import record_demos
from scape.tasks.block.env import ENV_ID, K_MAX, block_reward

OFF = {"observation_noise": False, "velocity_perturbation": False, "control_failure": False}


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def test_the_paper_modifications_are_applied_to_the_package_model():
    m = block_model.build_block_model()
    for name in block_model.FINGER_ACTUATORS:
        actuator = m.actuator(name)
        assert actuator.gainprm[0] == 250.0 and actuator.biasprm[1] == -250.0
        np.testing.assert_array_equal(actuator.ctrlrange, [-1.0, 1.0])
    for name in block_model.FINGER_JOINTS:
        assert m.joint(name).armature[0] == 1.0 and m.joint(name).damping[0] == 20.0
    for name in block_model.FINGER_BODIES:
        assert m.body(name).mass[0] == pytest.approx(0.4)
    assert m.body(block_model.OBJECT_BODY).mass[0] == pytest.approx(2.0)
    pairs = {frozenset((m.geom(int(a)).name, m.geom(int(b)).name)): int(c)
             for a, b, c in zip(m.pair_geom1, m.pair_geom2, m.pair_dim)}
    assert pairs == {frozenset(("object0", g)): 6 for g in block_model.FINGER_GEOMS}


@pytest.mark.parametrize("control,n_obs,n_act", [("stiffness", 15, 6), ("position", 13, 4)])
def test_spaces_labels_and_episode_length(control, n_obs, n_act):
    env = make(control=control)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (n_obs,) and env.action_space.shape == (n_act,)
    assert len(env.unwrapped.observation_labels) == n_obs
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (3,)
    for t in range(50):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated and truncated == (t == 49)


def test_goals_in_the_air_and_the_object_away_from_the_gripper():
    env = make(uncertainties=False).unwrapped
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        assert env.goal[2] > env.table_height
        offset = obs["observation"][3:5]
        assert np.linalg.norm(offset) >= 0.1 - 1e-9 and np.all(np.abs(offset) <= 0.15 + 1e-9)


def test_stiffness_is_limited_by_the_cxx_rules():
    env = make(control="stiffness", uncertainties=False)
    env.reset(seed=0)
    k_seen = []
    for a_k, a_lim in [(1, 1)] * 3 + [(1, -1)] * 8 + [(-1, 1)] * 8:
        _, _, _, _, info = env.step(np.array([0, 0, 0, -1, a_k, a_lim], np.float32))
        assert 0.0 <= info["k"] <= info["k_lim"] + 1e-12 <= K_MAX + 1e-12
        assert info["k_lim"] >= K_MAX / 25 - 1e-12
        k_seen.append(info["k"])
    assert min(k_seen) == 0.0 and max(k_seen) == K_MAX


def test_a_soft_grasp_squeezes_k_per_finger():
    """Closing fully (g = -1) on the block is a force command of k per finger: 2 k_max = 500 N in
    position control (the block breaks), 2 x 100 N after lowering k to 0.4 k_max (safe)."""
    from scape.tasks.block.demos import BlockDemoScript

    def final_squeeze(lower_k_steps: int) -> float:
        env = make(control="stiffness", uncertainties=False)
        obs, info = env.reset(seed=0)
        act = BlockDemoScript().start()
        for t in range(50):
            a_k = -1.0 if t < lower_k_steps else 0.0
            obs, _, _, _, info = env.step(np.append(act(obs, info), [a_k, 0.0]))
        assert info["is_success"] and info["is_safe"] == (lower_k_steps > 0)
        return -float(info["force_est"].sum())
    assert final_squeeze(0) == pytest.approx(2 * K_MAX, rel=0.01)
    assert final_squeeze(3) == pytest.approx(2 * 0.4 * K_MAX, rel=0.01)


def test_control_failure_repeats_the_finger_command_and_keeps_moving_the_arm():
    env = make(control="position", uncertainties=dict(OFF, control_failure=True)).unwrapped
    env.reset(seed=5)
    failures, applied = 0, 0.0
    for t in range(200):
        g = 0.01 if t % 2 else -0.01
        q_before = env.data.qpos[env._finger_qpos].copy()
        mocap_before = env.data.mocap_pos.copy()
        _, _, _, _, info = env.step(np.array([0.2, 0, 0, g], np.float32))
        failures += info["control_failure"]
        applied = applied if info["control_failure"] else float(np.float32(g))
        np.testing.assert_allclose(env.controller.setpoint, q_before + applied, atol=1e-12)
        assert not np.allclose(env.data.mocap_pos, mocap_before)  # the arm always moves
    assert 8 <= failures <= 35   # p = 0.1 over 200 steps


def test_observation_noise_enters_the_observation_and_the_achieved_goal():
    env = make(uncertainties=dict(OFF, observation_noise=True)).unwrapped
    obs, info = env.reset(seed=0)
    errors = []
    for _ in range(30):
        obs, _, _, _, info = env.step(np.zeros(6, np.float32))
        errors.append(obs["achieved_goal"] - info["object_position"])
    errors = np.array(errors)
    assert np.all(np.abs(errors) <= 0.01 + 1e-12) and np.abs(errors).max() > 0.005


def test_velocity_kick_only_near_the_gripper():
    env = make(uncertainties=dict(OFF, velocity_perturbation=True)).unwrapped
    env.reset(seed=0)  # the object starts >= 10 cm from the gripper: never kicked there
    before = env.data.qvel[env._object_dof:env._object_dof + 3].copy()
    for _ in range(3):
        env.step(np.zeros(6, np.float32))
    assert np.abs(env.data.qvel[env._object_dof:env._object_dof + 3] - before).max() < 0.05


def test_the_reward_is_the_papers_with_its_numbers():
    """d = 5 cm, alpha = 2e-3 per N (paper A.2); tests/test_task_env_contract.py checks that
    compute_reward is what step returns."""
    rng = np.random.default_rng(0)
    achieved, desired = rng.uniform(-0.1, 0.1, (2, 64, 3))
    forces = rng.uniform(-60.0, 0.0, (64, 2))
    np.testing.assert_allclose(make().unwrapped.compute_reward(achieved, desired, {"force_est": forces}),
                               block_reward(achieved, desired, forces, 0.05, 2e-3), rtol=1e-12)


def test_goal_with_force_option_follows_the_authors_layout():
    env = make(goal_includes_force=True, uncertainties=False)
    obs, _ = env.reset(seed=0)
    assert obs["achieved_goal"].shape == (5,) and np.all(obs["desired_goal"][3:] == 0)
    obs, reward, _, _, _ = env.step(env.action_space.sample())
    assert reward == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})


@pytest.mark.parametrize("estimate,low,high", [("deflection", -40.0, 0.0), ("commanded", -255.0, -240.0)])
def test_a_full_close_on_nothing_reads_as_the_force_estimate_says(estimate, low, high):
    """Fingers closed on nothing rest on their joint limit. The default estimate reads the spring's
    deflection, which the joint-limit rule keeps small; the authors' reading (``commanded``)
    is the push the law commands, -k per finger at k = k_max, the block touched or not."""
    env = make(force_estimate=estimate, uncertainties=False)
    env.reset(seed=0)
    for _ in range(15):
        _, _, _, _, info = env.step(np.array([0, 0, 0.5, -1, 0, 0], np.float32))   # lift, close
    assert info["object_grip_distance"] > 0.05                 # nothing between the fingers
    assert np.all((low < info["force_est"]) & (info["force_est"] < high))
    assert env.unwrapped.controller.config.force_estimate == estimate


def test_an_unknown_force_estimate_is_refused():
    with pytest.raises(ValueError, match="force_estimate must be one of deflection, commanded"):
        make(force_estimate="measured")


def test_an_unknown_kick_axis_is_refused():
    with pytest.raises(ValueError, match="kick_axis"):
        make(kick_axis="z")


@pytest.fixture(scope="module")
def demos():
    return record_demos(n=3, seed=0)


def test_scripted_demos_succeed_and_break_the_block(demos):
    assert len(demos) == 3 and demos.actions.shape == (3, 50, 4) and demos.obs.shape == (3, 51, 13)
    assert demos.info["is_success"][:, -1].all()
    assert not demos.info["is_safe"].all()        # closing fully at k_max squeezes > 300 N
    assert demos.info["force_est"].shape == (3, 50, 2)


def test_augmented_demos_replay_to_the_same_states(demos):
    aug = augment_to_stiffness(demos)
    for i in range(len(aug)):
        env = make(control="stiffness", uncertainties=False)
        obs, _ = env.reset(seed=int(aug.episode_seed[i]))
        states = [obs["observation"]]
        for a in aug.actions[i]:
            states.append(env.step(a)[0]["observation"])
        np.testing.assert_array_equal(np.array(states), aug.obs[i])


def test_demos_cli(tmp_path, capsys):
    from scape.cli.demos import main

    out = tmp_path / "block.npz"
    assert main(["--env", "block", "--n", "1", "--out", str(out)]) == 0
    assert load_demos(out).metadata["env_id"] == ENV_ID
    for bad in ("0", "-3", "x"):
        assert main(["--env", "block", "--n", bad, "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "argument --n: must be at least 1" in err and "argument --n: expected a whole number" in err


def test_env_throughput_stays_near_physics():
    """Not a timing test: one env step runs exactly 20 physics steps."""
    env = make().unwrapped
    env.reset(seed=0)
    before = env.data.time
    env.step(np.zeros(6, np.float32))
    assert env.data.time - before == pytest.approx(20 * env.model.opt.timestep)
    assert isinstance(env.model, mujoco.MjModel)


def test_block_cli_short_training_exports_a_policy(tmp_path):
    """CI: one short epoch of Block through the installed entry points."""
    import subprocess
    import sys
    from pathlib import Path

    scripts = Path(sys.executable).parent
    run = tmp_path / "run"
    cmd = [str(scripts / "scape-train"), "--env", "block", "--epochs", "1", "--cycles", "2",
           "--batches", "3", "--test-episodes", "2", "--out", str(run), "--demos",
           str(tmp_path / "demos.npz"), "--no-progress", "--no-compile"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (run / "policy.pt").is_file()
    evaluated = subprocess.run([str(scripts / "scape-eval"), "--policy", str(run / "policy.pt"),
                                "--episodes", "2"],   # no --env: the policy's own, from its metadata
                               capture_output=True, text=True, timeout=300)
    assert evaluated.returncode == 0 and "overall  success" in evaluated.stdout, evaluated.stderr
    assert "env scape/Block-v0" in evaluated.stdout
