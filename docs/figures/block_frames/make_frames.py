"""Still frames of Block for docs/block_env.md: the scripted demonstration (scape/tasks/block/demos.py)
run in stiffness control with k lowered to 0.4 k_max in the first three steps, so that the full close
squeezes the block with 2 x 100 N (under its 300 N limit) instead of the position controller's 500 N.

    .venv/bin/python docs/figures/block_frames/make_frames.py [--out docs/figures/block_frames] [--seed 0]

Writes step_000.png (start), step_010.png (descending), step_020.png (grasped), step_049.png (end of the
episode, block at the goal). Headless: scape picks the GL backend (scape.rendering).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import scape  # noqa: F401 - registers the envs, picks MUJOCO_GL
from scape.tasks.block.demos import BlockDemoScript
from scape.video import FrameRecorder, save_frames

STEPS = (0, 10, 20, 49)
LOWER_K_STEPS = 3


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=str(Path(__file__).parent))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = FrameRecorder(gym.make("scape/Block-v0", render_mode="rgb_array", render_size=(360, 480),
                                 uncertainties=False))
    act = BlockDemoScript().start()
    obs, info = env.reset(seed=args.seed)
    squeeze = []
    for t in range(max(STEPS)):
        a_k = -1.0 if t < LOWER_K_STEPS else 0.0
        obs, _, _, _, info = env.step(np.append(act(obs, info), [a_k, 0.0]).astype(np.float32))
        squeeze.append(-float(np.sum(info["force_est"])))
    names = [f"step_{s:03d}" for s in STEPS]
    for path in save_frames(args.out, [env.frames[s] for s in STEPS], names):
        print(path)
    print(f"k {info['k']:.0f} N/m, peak estimated squeeze {max(squeeze):.0f} N, "
          f"success {info['is_success']}, safe {info['is_safe']}")
    env.close()


if __name__ == "__main__":
    main()
