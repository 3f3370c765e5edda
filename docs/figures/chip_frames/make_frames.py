"""Still frames of Chip for docs/chip_env.md: the authors' scripted push (scape/tasks/chip/demos.py)
in position control, uncertainties off, as the demonstrations are recorded: the fingertip reaches the
chip with a slight press, then slides it up the incline to the goal pressing with the full wrist
command (and crushes it: the chip turns red once the filtered touch force passes 200 N).

    .venv/bin/python docs/figures/chip_frames/make_frames.py [--out docs/figures/chip_frames] [--seed 0]

Writes step_000.png (start), step_008.png, step_020.png and step_049.png (end of the episode).
Headless: scape picks the GL backend (scape.rendering).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

import scape  # noqa: F401 - registers the envs, picks MUJOCO_GL
from scape.tasks.chip.demos import ChipDemoScript
from scape.video import FrameRecorder, save_frames

STEPS = (0, 8, 20, 49)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=str(Path(__file__).parent))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = FrameRecorder(gym.make("scape/Chip-v0", control="position", render_mode="rgb_array",
                                 render_size=(360, 480), uncertainties=False))
    act = ChipDemoScript().start()
    obs, info = env.reset(seed=args.seed)
    peak = 0.0
    for _ in range(max(STEPS)):
        obs, _, _, _, info = env.step(act(obs, info))
        peak = max(peak, info["force_true_peak"])
    names = [f"step_{s:03d}" for s in STEPS]
    for path in save_frames(args.out, [env.frames[s] for s in STEPS], names):
        print(path)
    print(f"success {info['is_success']}, peak filtered touch force {peak:.0f} N")
    env.close()


if __name__ == "__main__":
    main()
