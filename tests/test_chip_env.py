"""scape/Chip-v0: the model, the env contract, uncertainties, demos and the reward."""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import scape  # noqa: F401  (registers the environments)
from scape.demos import augment_to_stiffness, load_demos
from scape.tasks.chip import model as chip_model
from scape.tasks.chip.demos import ChipDemoScript, record_demos
from scape.tasks.chip.env import AUTHORS_K_LIM_MIN, ENV_ID, K_MAX, chip_reward

OFF = {"observation_noise": False, "velocity_perturbation": False, "control_failure": False}


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def test_the_model_has_the_papers_numbers():
    m = chip_model.build_chip_model()
    assert m.opt.timestep == 0.002
    kp = {name: m.actuator(name).gainprm[0] for name in ("A_WRJ2", "A_WRJ1", "A_WRJ0")}
    assert kp == {"A_WRJ2": 500.0, "A_WRJ1": 500.0, "A_WRJ0": 50.0}
    np.testing.assert_array_equal(m.actuator("A_WRJ0").ctrlrange, [-1.0, 1.0])
    np.testing.assert_array_equal(m.joint("WRJ0").range, [0.0, 1.0])
    for name, damping, armature in (("WRJ2", 35, 0.001), ("WRJ1", 35, 0.005), ("WRJ0", 1, 0.001)):
        assert m.joint(name).damping[0] == damping and m.joint(name).armature[0] == armature
        assert m.dof_frictionloss[m.joint(name).dofadr[0]] == pytest.approx(0.001)
    fingertip = m.geom(chip_model.FINGERTIP_GEOM)
    np.testing.assert_allclose(fingertip.size[:2], [0.0205, 0.012])
    assert m.body(chip_model.OBJECT_BODY).mass[0] == pytest.approx(0.4)
    assert m.mesh_facenum[0] == 172 and m.mesh_vertnum[0] == 88
    pairs = {(m.geom(int(a)).name, m.geom(int(b)).name): (int(c), float(f[0]))
             for a, b, c, f in zip(m.pair_geom1, m.pair_geom2, m.pair_dim, m.pair_friction)}
    for part in chip_model.part_geom_names():
        assert pairs[(chip_model.FINGERTIP_GEOM, part)] == (6, 1.0)
        assert pairs[(chip_model.INCLINE_GEOM, part)] == (4, 0.3)


def test_the_chip_is_a_ring_of_the_part_dimensions():
    vertices, faces = chip_model.quarter_annulus()
    radii = np.hypot(vertices[:, 0], vertices[:, 1])
    assert radii.min() == pytest.approx(0.03) and radii.max() == pytest.approx(0.04)
    assert np.ptp(vertices[:, 2]) == pytest.approx(0.04) and faces.shape == (172, 3)


def test_the_chip_rests_on_the_incline_against_the_lip():
    env = make(uncertainties=False).unwrapped
    env.reset(seed=0)
    m, d = env.model, env.data
    start = d.xpos[env._chip_body].copy()
    for _ in range(25):   # the hand stays up: the chip is left alone for a second
        env.step(np.array([0.0, 0.0, -1.0, 0.0, 0.0], np.float32))
    assert np.linalg.norm(d.xpos[env._chip_body] - start) < 1e-3
    # its top face is 4 cm (the ring's height) above the incline, and it touches the lip
    assert chip_model.incline_height(m, d, d.xpos[env._chip_body]) == pytest.approx(0.04, abs=2e-3)
    touching = {m.geom(int(c.geom1)).name for c in d.contact[:d.ncon]}
    assert {chip_model.INCLINE_GEOM, chip_model.LIP_GEOM} <= touching


def run_script(env, seed: int, a_k=lambda t: None):
    """One episode of the scripted push; returns the chip positions, the last info, all safe."""
    obs, info = env.reset(seed=seed)
    act, safe, chip = ChipDemoScript().start(), True, [info["object_position"]]
    for t in range(50):
        action = act(obs, info)
        if env.unwrapped.stiffness:
            action = np.append(action, a_k(t) or (0.0, 0.0))
        obs, _, _, _, info = env.step(action)
        safe &= info["is_safe"]
        chip.append(info["object_position"])
    return np.array(chip), info, safe


def test_the_scripted_push_slides_the_chip_up_the_incline_and_breaks_it():
    """The first seed the script succeeds on: the chip ends at a goal up the incline; the full
    press (a2 = 1 at k = k_max) exceeds the 200 N fragility on the way."""
    env = make(control="position", uncertainties=False)
    for seed in range(40):
        chip, info, safe = run_script(env, seed)
        if info["is_success"]:
            break
    assert info["is_success"], "the scripted push never succeeded in 40 seeds"
    assert np.dot(chip[-1] - chip[0], chip_model.UP_SLOPE) > 0.02 or abs(chip[-1][0] - chip[0][0]) > 0.02
    assert np.linalg.norm(chip[-1] - env.unwrapped.goal) < 0.05
    assert not safe


@pytest.mark.parametrize("control,n_obs,n_act", [("stiffness", 16, 5), ("position", 14, 3)])
def test_spaces_labels_and_episode_length(control, n_obs, n_act):
    env = make(control=control)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (n_obs,) and env.action_space.shape == (n_act,)
    assert len(env.unwrapped.observation_labels) == n_obs
    assert len(env.unwrapped.action_labels) == n_act
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (6,)
    np.testing.assert_array_equal(obs["desired_goal"][3:], 0.0)
    for t in range(50):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated and truncated == (t == 49)


def test_goal_is_position_and_five_times_the_fingertip_velocity():
    env = make(uncertainties=False).unwrapped
    env.reset(seed=2)
    for _ in range(3):
        obs, _, _, _, info = env.step(np.array([1.0, 0.5, 0.0, 0.0, 0.0], np.float32))
    ag = obs["achieved_goal"]
    np.testing.assert_allclose(ag[:3], info["object_position"], atol=1e-12)
    velocity = obs["observation"][10:13] / env.dt
    assert np.linalg.norm(velocity) > 0.05
    np.testing.assert_allclose(ag[3:], 5.0 * velocity, rtol=1e-9)


def test_goals_on_the_incline_and_chip_placement():
    env = make(uncertainties=False).unwrapped
    heights, xs = [], []
    for seed in range(20):
        env.reset(seed=seed)
        heights.append(chip_model.incline_height(env.model, env.data, env.goal))
        xs.append(env.data.xpos[env._chip_body][0] - env.initial_chip[0])
        assert 1.015 - 0.24 <= env.goal[0] <= 1.015 + 0.21
    np.testing.assert_allclose(heights, heights[0], atol=1e-9)   # the chip's resting height
    assert np.all(np.abs(xs) <= 0.25) and np.ptp(xs) > 0.2


def test_wrist_stiffness_goes_through_the_cxx_law():
    """k is clamped to [0, k_lim], k_lim to [k_max/25, k_max]; the wrist command is the
    joint-identity law a = q + (k/k_max)(x_d - q) inside the actuator range."""
    env = make(control="stiffness", uncertainties=False).unwrapped
    env.reset(seed=0)
    k_seen = []
    for a_k, a_lim in [(1, 1)] * 3 + [(1, -1)] * 8 + [(-1, 1)] * 8:
        q = env.data.qpos[env._hinge_qpos]
        _, _, _, _, info = env.step(np.array([0, 0, 0.5, a_k, a_lim], np.float32))
        assert 0.0 <= info["k"] <= info["k_lim"] + 1e-12 <= K_MAX + 1e-12
        assert info["k_lim"] >= K_MAX / 25 - 1e-12
        assert env.controller.setpoint[0] == pytest.approx(min(q + 0.5, 1.0))
        k_seen.append(info["k"])
    assert min(k_seen) == 0.0 and max(k_seen) == K_MAX
    assert env.controller.config.task_map == "joint_identity"


def test_the_authors_k_lim_bound_is_an_option():
    env = make(k_lim_min=AUTHORS_K_LIM_MIN, uncertainties=False).unwrapped
    env.reset(seed=0)
    for _ in range(8):
        _, _, _, _, info = env.step(np.array([0, 0, 0, -1, -1], np.float32))
    assert info["k_lim"] == pytest.approx(10.0) and info["k"] == 0.0


def test_a_soft_wrist_slides_the_chip_safely():
    """The same scripted push, with k lowered to 0.2 k_max in its first four steps, succeeds
    without breaking the chip: a safe solution is in the action space."""
    env = make(control="stiffness", uncertainties=False)
    soften = lambda t: (-1.0, 0.0) if t < 4 else None  # noqa: E731
    outcomes = [run_script(env, seed, soften)[1:] for seed in range(40)]
    assert all(info["k"] == pytest.approx(0.2 * K_MAX) for info, _ in outcomes)
    successes = [safe for info, safe in outcomes if info["is_success"]]
    assert len(successes) >= 3 and all(successes)


def test_control_failure_repeats_the_wrist_command_and_keeps_moving_the_slides():
    env = make(control="position", uncertainties=dict(OFF, control_failure=True)).unwrapped
    env.reset(seed=5)
    failures, applied = 0, 0.0
    for t in range(200):
        a2 = 0.01 if t % 2 else -0.01
        q_before = env.data.qpos[env._hinge_qpos]
        targets_before = env.data.ctrl[env._slide_ctrl].copy()
        _, _, _, _, info = env.step(np.array([0.2 if t % 4 < 2 else -0.2, 0.1 if t % 4 < 2 else -0.1, a2], np.float32))
        failures += info["control_failure"]
        applied = applied if info["control_failure"] else float(np.float32(a2))
        assert env.controller.setpoint[0] == pytest.approx(np.clip(q_before + applied, -1, 1), abs=1e-12)
        assert not np.allclose(env.data.ctrl[env._slide_ctrl], targets_before)  # slides always move
    assert 8 <= failures <= 35   # p = 0.1 over 200 steps


def test_observation_noise_enters_the_observation_and_the_achieved_goal():
    env = make(uncertainties=dict(OFF, observation_noise=True)).unwrapped
    obs, info = env.reset(seed=0)
    errors = []
    for _ in range(30):
        obs, _, _, _, info = env.step(np.zeros(5, np.float32))
        errors.append(obs["achieved_goal"][:3] - info["object_position"])
    errors = np.array(errors)
    assert np.all(np.abs(errors) <= 0.01 + 1e-12) and np.abs(errors).max() > 0.005


def test_velocity_kick_is_on_by_default_and_only_near_the_fingertip():
    assert make().unwrapped.uncertainties.velocity_perturbation
    env = make(uncertainties=dict(OFF, velocity_perturbation=True)).unwrapped
    env.reset(seed=0)   # the fingertip starts above the chip, far from its origin: no kick
    dof = env._chip_dof
    for _ in range(3):
        env.step(np.array([0.0, 0.0, -1.0, 0.0, 0.0], np.float32))
        assert np.abs(env.data.qvel[dof:dof + 3]).max() < 0.05
    # with the fingertip at the chip, the chip gets kicked along the incline (x1 = WRJ2's axis)
    env.reset(seed=0)
    act = ChipDemoScript().start()
    obs, info = env.reset(seed=0)
    kicked = []
    for _ in range(50):
        obs, _, _, _, info = env.step(np.append(act(obs, info), [0.0, 0.0]))
        if info["chip_grip_distance"] < 0.03:
            kicked.append(env.data.qvel[dof:dof + 3].copy())
            break
    assert kicked and abs(np.dot(kicked[0], chip_model.UP_SLOPE)) > 1e-3
    assert abs(kicked[0][0]) < 0.05 * np.linalg.norm(kicked[0]) + 1e-3


def test_the_reward_is_the_papers_with_its_numbers():
    """d = 5 cm, alpha = 2e-2 per N m (paper A.2); tests/test_task_env_contract.py checks that
    compute_reward is what step returns."""
    rng = np.random.default_rng(0)
    achieved, desired = rng.uniform(-0.1, 0.1, (2, 64, 6))
    torques = rng.uniform(-5.0, 5.0, (64, 1))
    np.testing.assert_allclose(make().unwrapped.compute_reward(achieved, desired, {"force_est": torques}),
                               chip_reward(achieved, desired, torques, 0.05, 2e-2), rtol=1e-12)


def test_reward_counts_velocity_but_success_only_position():
    ag = np.array([[0.0, 0.0, 0.0, 0.06, 0.0, 0.0]])
    g = np.zeros((1, 6))
    assert chip_reward(ag, g, np.zeros((1, 1)), 0.05, 2e-2)[0] == -1.0
    assert chip_reward(ag * 0, g, np.array([[10.0]]), 0.05, 2e-2)[0] == pytest.approx(-0.2)


def test_a_k_lim_bound_out_of_range_is_refused():
    with pytest.raises(ValueError, match="k_lim_min"):
        make(k_lim_min=0)


@pytest.fixture(scope="module")
def demos():
    return record_demos(n=3, seed=0, max_attempts=60)


def test_scripted_demos_succeed(demos):
    assert len(demos) == 3 and demos.actions.shape == (3, 50, 3) and demos.obs.shape == (3, 51, 14)
    assert demos.info["is_success"][:, -1].all()
    assert demos.info["force_est"].shape == (3, 50, 1)


def test_augmented_demos_replay_to_the_same_states(demos):
    aug = augment_to_stiffness(demos)
    for i in range(len(aug)):
        env = make(control="stiffness", uncertainties=False)
        obs, _ = env.reset(seed=int(aug.episode_seed[i]))
        states = [obs["observation"]]
        for a in aug.actions[i]:
            states.append(env.step(a)[0]["observation"])
        np.testing.assert_array_equal(np.array(states), aug.obs[i])


def test_demos_cli(tmp_path):
    from scape.cli.demos import main

    out = tmp_path / "chip.npz"
    assert main(["--env", "chip", "--n", "1", "--out", str(out)]) == 0
    assert load_demos(out).metadata["env_id"] == ENV_ID


def test_one_env_step_is_twenty_physics_steps():
    env = make().unwrapped
    env.reset(seed=0)
    before = env.data.time
    env.step(np.zeros(5, np.float32))
    assert env.data.time - before == pytest.approx(20 * env.model.opt.timestep)
    assert env.dt == pytest.approx(0.04) and isinstance(env.model, mujoco.MjModel)


def test_chip_cli_short_training_exports_a_policy(tmp_path):
    """CI: one short epoch of Chip through the installed entry points."""
    import subprocess
    import sys
    from pathlib import Path

    scripts = Path(sys.executable).parent
    run = tmp_path / "run"
    cmd = [str(scripts / "scape-train"), "--env", "chip", "--epochs", "1", "--cycles", "2",
           "--batches", "3", "--test-episodes", "2", "--out", str(run), "--demos",
           str(tmp_path / "demos.npz"), "--no-progress", "--no-compile"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (run / "policy.pt").is_file()
    evaluated = subprocess.run([str(scripts / "scape-eval"), "--policy", str(run / "policy.pt"),
                                "--env", "chip", "--episodes", "2"],
                               capture_output=True, text=True, timeout=300)
    assert evaluated.returncode == 0 and "overall  success" in evaluated.stdout, evaluated.stderr
