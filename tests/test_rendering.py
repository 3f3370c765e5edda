"""Headless rendering (scape.rendering picks MUJOCO_GL) and videos (scape.video, scape-eval --video)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import scape  # noqa: F401 - registers the envs and chooses the GL backend
from scape.rendering import gl_backend


def distinct_colours(frame: np.ndarray) -> int:
    return len(np.unique(frame.reshape(-1, frame.shape[-1]), axis=0))


def test_a_headless_backend_is_chosen():
    backend, why = gl_backend()
    if "MUJOCO_GL" in os.environ and why == "set by the user":
        pytest.skip(f"MUJOCO_GL={backend} set by the user")
    assert backend in ("egl", "osmesa"), why
    assert os.environ["MUJOCO_GL"] == backend


def test_the_choice_respects_mujoco_gl_and_falls_back_in_a_fresh_process():
    code = ("import os, scape; from scape.rendering import gl_backend; "
            "import json; print(json.dumps([gl_backend()[0], gl_backend()[1], os.environ.get('MUJOCO_GL')]))")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], env={**env, "MUJOCO_GL": "osmesa"}, cwd=os.sep,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ["osmesa", "set by the user", "osmesa"]
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=os.sep, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    backend, _, value = json.loads(out.stdout.strip().splitlines()[-1])
    assert backend in ("egl", "osmesa") and value == backend


def test_nufingers_renders_headless_and_the_fingers_show_moving():
    env = gym.make("scape/NuFingers-v0", render_mode="rgb_array")
    env.reset(seed=0)
    before = env.render()
    assert before.shape == (480, 640, 3) and before.dtype == np.uint8
    assert distinct_colours(before) > 50, "blank or nearly blank frame"
    assert before.min() < 100 and before.max() > 200  # dark and light pixels: not one flat colour
    for _ in range(3):  # close in and turn: the fingers move in the top view
        env.step(np.array([-1.0, 1.0, 0.0, 0.0]))
    after = env.render()
    assert after.shape == before.shape and after.dtype == np.uint8
    changed = np.any(before != after, axis=-1).mean()
    assert changed > 0.01, f"only {changed:.4f} of the pixels changed after the fingers moved"
    assert np.array_equal(env.render(), after)  # rendering alone changes nothing
    env.close()


def test_frame_recorder_and_gif_writer(tmp_path):
    from PIL import Image

    from scape.video import FrameRecorder, VideoError, render_fps, save_frames, write_video

    with pytest.raises(VideoError, match="render_mode=None"):
        FrameRecorder(gym.make("scape/NuFingers-v0"))
    env = FrameRecorder(gym.make("scape/NuFingers-v0", render_mode="rgb_array", render_size=(60, 80)))
    env.reset(seed=1)
    for _ in range(4):
        env.step(np.array([-1.0, 1.0, 0.0, 0.0]))
    env.recording = False
    env.step(np.zeros(4))
    assert len(env.frames) == 5 and env.frames[0].shape == (60, 80, 3)
    path = write_video(tmp_path / "clip.gif", env.frames, render_fps(env))
    with Image.open(path) as gif:
        assert gif.size == (80, 60) and gif.n_frames == 5
        assert gif.info["duration"] == 200  # render_fps 5: the policy step of 0.2 s
    pngs = save_frames(tmp_path, env.frames[:2], ["a", "b"])
    assert [p.name for p in pngs] == ["a.png", "b.png"]
    with Image.open(pngs[1]) as png:
        assert png.size == (80, 60)
    env.close()
    with pytest.raises(VideoError, match="unknown video format"):
        write_video(tmp_path / "clip.avi", [np.zeros((4, 4, 3), np.uint8)], 5)
    with pytest.raises(VideoError, match="does not exist"):
        write_video(tmp_path / "no" / "clip.gif", [np.zeros((4, 4, 3), np.uint8)], 5)
    with pytest.raises(VideoError, match="no frames"):
        write_video(tmp_path / "clip.gif", [], 5)


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory):
    """A small untrained SCAPE policy for NuFingers, exported as scape-train does."""
    import torch

    from scape.learner.ddpg_bc import AgentConfig, DDPGBC
    from scape.learner.export import export_policy

    torch.manual_seed(0)
    agent = DDPGBC(AgentConfig(obs_dim=15, goal_dim=1, action_dim=4, T=75))
    meta = {"env": "nufingers", "env_id": "scape/NuFingers-v0", "env_version": "v0", "control": "stiffness",
            "method": "scape", "obs_dim": 15, "goal_dim": 1, "action_dim": 4, "k_max": 1.0}
    path = tmp_path_factory.mktemp("policy") / "policy.pt"
    export_policy(agent, meta, path)
    return path


def test_scape_eval_writes_a_gif_of_the_first_episodes(policy_file, tmp_path, capsys):
    from PIL import Image

    from scape.cli.evaluate import main

    video = tmp_path / "eval.gif"
    rc = main(["--policy", str(policy_file), "--episodes", "2", "--video", str(video), "--video-episodes", "1"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert f"video {video}: 1 episode(s), 76 frames" in out
    with Image.open(video) as gif:
        assert gif.n_frames == 76 and gif.size == (640, 480)  # reset + 75 steps
        first = np.asarray(gif.convert("RGB"))
        gif.seek(75)
        last = np.asarray(gif.convert("RGB"))
    assert distinct_colours(first) > 20 and not np.array_equal(first, last)


@pytest.mark.parametrize("extra,expected", [
    (["--video", "/nonexistent-folder/eval.gif"], "folder /nonexistent-folder does not exist"),
    (["--video", "{tmp}/eval.avi"], "unknown video format '.avi'"),
    (["--video", "{tmp}/eval"], "unknown video format '(no extension)'"),
    (["--video", "{tmp}"], "unknown video format"),
    (["--video", "{tmp}/eval.gif", "--video-episodes", "0"], "--video-episodes: must be at least 1, got 0"),
    (["--video", "{tmp}/eval.gif", "--video-episodes", "3"], "--video-episodes = 3 is more than --episodes = 1"),
])
def test_scape_eval_refuses_bad_video_arguments_in_one_line(policy_file, tmp_path, capsys, extra, expected):
    from scape.cli.evaluate import main

    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    rc = main(["--policy", str(policy_file), "--episodes", "1"] + extra)
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert expected in err, err
    assert not list(tmp_path.glob("*.gif"))  # refused before any episode ran


@pytest.mark.parametrize("env_id,action", [
    ("scape/Chip-v0", np.array([-1.0, 1.0, 0.3, 0.0, 0.0])),
    ("scape/Block-v0", np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0])),
])
def test_joint_space_tasks_render_headless_and_show_the_robot_moving(env_id, action):
    env = gym.make(env_id, render_mode="rgb_array", uncertainties=False)
    env.reset(seed=0)
    before = env.render()
    assert before.shape == (480, 640, 3) and before.dtype == np.uint8
    assert distinct_colours(before) > 50, "blank or nearly blank frame"
    for _ in range(5):
        env.step(action)
    after = env.render()
    changed = np.any(before != after, axis=-1).mean()
    assert changed > 0.005, f"only {changed:.4f} of the pixels changed after the robot moved"
    assert np.array_equal(env.render(), after)
    env.close()


@pytest.fixture(scope="module")
def chip_policy_file(tmp_path_factory):
    """A small untrained SCAPE policy for Chip, exported as scape-train does."""
    import torch

    from scape.learner.ddpg_bc import AgentConfig, DDPGBC
    from scape.learner.export import export_policy

    torch.manual_seed(0)
    agent = DDPGBC(AgentConfig(obs_dim=16, goal_dim=6, action_dim=5, T=50))
    from scape.tasks import get_task

    meta = {"env": "chip", "env_id": "scape/Chip-v0", "env_version": get_task("chip").version,
            "control": "stiffness",
            "method": "scape", "obs_dim": 16, "goal_dim": 6, "action_dim": 5, "k_max": 50.0}
    path = tmp_path_factory.mktemp("chip_policy") / "policy.pt"
    export_policy(agent, meta, path)
    return path


def test_scape_eval_writes_a_gif_of_a_chip_episode(chip_policy_file, tmp_path, capsys):
    from PIL import Image

    from scape.cli.evaluate import main

    video = tmp_path / "chip.gif"
    rc = main(["--policy", str(chip_policy_file), "--env", "chip", "--episodes", "1", "--video", str(video)])
    captured = capsys.readouterr()
    out = captured.out
    assert rc == 0, captured.err
    assert f"video {video}: 1 episode(s), 51 frames" in out
    with Image.open(video) as gif:
        assert gif.n_frames == 51 and gif.size == (640, 480)
        assert gif.info["duration"] == 40   # render_fps 25: the policy step of 0.04 s
