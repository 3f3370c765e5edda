"""Still frames of NuFingers for docs/nufingers_env.md: the scripted test policy ``scripted:rotate``
(scape-deploy's) grasps the block and turns it to the goal, seen by the model's camera "top".

    .venv/bin/python docs/figures/frames/make_frames.py [--out docs/figures/frames] [--seed 0]

Writes step_000.png (start), step_008.png (grasped), step_030.png (turning), step_075.png (end of the
episode). Headless: scape picks the GL backend (scape.rendering). Frames from scape.video.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import scape  # noqa: F401 - registers the env, picks MUJOCO_GL
from scape.deploy.policies import ScriptedPolicy
from scape.video import FrameRecorder, save_frames

STEPS = (0, 8, 30, 75)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=str(Path(__file__).parent))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = FrameRecorder(gym.make("scape/NuFingers-v0", render_mode="rgb_array", render_size=(360, 480),
                                 uncertainties=False, domain_randomisation=False))
    policy = ScriptedPolicy("rotate")
    obs, _ = env.reset(seed=args.seed)
    for _ in range(max(STEPS)):
        obs, _, _, _, info = env.step(np.clip(policy(obs["observation"], obs["desired_goal"]), -1, 1))
    names = [f"step_{s:03d}" for s in STEPS]
    for path in save_frames(args.out, [env.frames[s] for s in STEPS], names):
        print(path)
    print(f"goal {float(obs['desired_goal'][0]):+.3f} rad, object {info['object_angle']:+.3f} rad, "
          f"success {info['is_success']}")
    env.close()


if __name__ == "__main__":
    main()
