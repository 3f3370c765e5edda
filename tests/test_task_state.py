"""After every env step the C++ loop leaves ``env.unwrapped.data`` with poses and velocities that
match the integrated state (what the observation and rendering read), without a full mj_forward."""
import gymnasium as gym
import mujoco
import numpy as np
import pytest

import scape  # noqa: F401

FIELDS = ("xpos", "xquat", "xipos", "geom_xpos", "site_xpos", "cam_xpos", "light_xpos", "ten_length",
          "subtree_com", "cvel")


@pytest.mark.parametrize("env_id", ["scape/NuFingers-v0", "scape/Block-v0", "scape/Chip-v0"])
def test_poses_and_velocities_after_a_step_are_those_of_mj_forward(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    env.action_space.seed(0)
    for _ in range(5):
        env.step(env.action_space.sample())
    after_step = {name: getattr(u.data, name).copy() for name in FIELDS}
    qpos, qvel = u.data.qpos.copy(), u.data.qvel.copy()
    mujoco.mj_forward(u.model, u.data)
    np.testing.assert_array_equal(u.data.qpos, qpos)
    np.testing.assert_array_equal(u.data.qvel, qvel)
    for name in FIELDS:
        np.testing.assert_array_equal(after_step[name], getattr(u.data, name), err_msg=name)
    env.close()



def test_the_loop_runs_without_the_profiler_clock_the_mujoco_package_installs():
    """mujoco installs a clock (mjcb_time) when it wraps an mjData; reading it costs about a fifth
    of a NuFingers step. The loop switches it off: MuJoCo's step timer no longer accumulates time."""
    env = gym.make("scape/NuFingers-v0")
    env.reset(seed=0)
    model = env.unwrapped.model
    step_timer = mujoco.mjtTimer.mjTIMER_STEP
    probe = mujoco.MjData(model)  # installs the clock again
    mujoco.mj_step(model, probe)
    timed = probe.timer[step_timer].duration
    assert timed > 0.0
    env.step(env.action_space.sample())
    assert env.unwrapped.data.timer[step_timer].duration == 0.0
    mujoco.mj_step(model, probe)
    assert probe.timer[step_timer].duration == timed
    env.close()
