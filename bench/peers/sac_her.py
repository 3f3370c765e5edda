"""The peer a user would pick instead: Stable-Baselines3's SAC + HerReplayBuffer, as a run directory.

    python bench/peers/sac_her.py --env nufingers --out runs/peers/nufingers/sb3-sac-her_s0
                                 [--steps 100000] [--seed 0] [--resume]
                                 [--cycles 20] [--eval-episodes 100]

SAC ('MultiInputPolicy') with HER ('future', k = 4), 3 x 256 networks, batch 256, gamma 1 - 1/T,
one torch thread, no demonstrations, SB3's defaults otherwise (learning rate 3e-4, tau 0.005,
entropy coefficient 'auto', one gradient step per env step after 100 random steps). The replay
buffer holds the whole run (``--steps``), so nothing is ever evicted, as with SB3's 1e6 default at
this budget.

Scored as this toolkit scores its own runs, so that ``scape-report`` puts the two side by side:
every epoch (the trainer's 20 episodes, 20 x T env steps) 10 greedy test episodes go into
``metrics.csv`` under the trainer's column names; at the end the same 100-episode evaluation as
``scape-eval`` (the same episode seeds, ``scape.learner.rollout.evaluation_summary``) goes into
``eval.json``. ``wall_time_s`` counts training and the per-epoch tests. ``--resume`` continues an
interrupted run from its last checkpoint (every 10 epochs; SB3's model and replay buffer), not
bit-exactly: the env's random stream restarts.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

METHOD = "sb3-sac-her"
CYCLES = 20              # episodes per epoch, as scape-train's default
TEST_EPISODES = 10
EVAL_EPISODES = 100
EVAL_SEED = 10_000       # scape-eval's first episode seed
CHECKPOINT_EVERY = 10    # epochs
COLUMNS = ["epoch", "stage", "env_steps", "wall_time_s", "eval_task_success",
           "eval_safety_success", "eval_overall_success", "mean_force_est", "mean_force_true",
           "mean_k", "mean_k_lim"]


class LastObservation(gym.Wrapper):
    """Keeps the latest observation dict: SB3's policy reads all of it (achieved goal included),
    ``run_episode`` hands a policy the observation and the desired goal only."""

    def reset(self, **kwargs):
        self.obs, info = self.env.reset(**kwargs)
        return self.obs, info

    def step(self, action):
        out = self.env.step(action)
        self.obs = out[0]
        return out


def _sac(env, steps: int, seed: int, T: int):
    from stable_baselines3 import SAC, HerReplayBuffer

    return SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
               replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future",
                                     "copy_info_dict": True},   # the reward reads the force estimate
               policy_kwargs={"net_arch": [256, 256, 256]}, batch_size=256, gamma=1.0 - 1.0 / T,
               buffer_size=max(steps, 1), seed=seed, verbose=0, device="cpu")


def _quiet(model):
    """The model with a logger that writes nowhere: SB3's default makes an empty folder in the
    temporary directory at every learn(); the run's figures go to metrics.csv."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _episodes(model, env: LastObservation, T: int, seeds) -> list[dict]:
    from scape.learner.rollout import run_episode

    def act(o, g):
        return model.predict(env.obs, deterministic=True)[0]
    return [run_episode(env, act, T, int(s))[1] for s in seeds]


def _append_row(path: Path, row: dict) -> None:
    new = not path.exists()
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


def _rewrite_rows(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def _start_or_resume(out: Path, env_name: str, train_env, steps: int, seed: int, T: int,
                     resume: bool):
    """(the SAC model, the epochs it has done): a new one, or the run in ``out`` continued."""
    from stable_baselines3 import SAC

    from scape.run_dir import read_metrics

    metrics, checkpoint = out / "metrics.csv", out / "sac.zip"
    rows = read_metrics(out)
    if not (resume and checkpoint.exists()):
        if rows or checkpoint.exists():
            raise SystemExit(f"{out} already holds a run; --resume continues it")
        return _quiet(_sac(train_env, steps, seed, T)), []
    stored = json.loads((out / "config.json").read_text())["train"]
    if stored["steps"] != steps or stored["env"] != env_name:
        raise SystemExit(f"{out} is a run of {stored['steps']} env steps on {stored['env']}; "
                         "resume it with the same --env, --steps and --cycles")
    model = _quiet(SAC.load(checkpoint, env=train_env, device="cpu"))
    # checkpoints are taken at the end of an episode: no trajectory to cut
    model.load_replay_buffer(out / "replay.pkl", truncate_last_traj=False)
    done = int(model.num_timesteps // (stored["cycles"] * T))
    rows = [r for r in rows if int(r["epoch"]) <= done]
    _rewrite_rows(metrics, rows)
    return model, rows


class _EveryEpoch:
    """At the end of every epoch: the test episodes into metrics.csv, a line of progress, and
    every CHECKPOINT_EVERY epochs SB3's model and replay buffer (a BaseCallback's _on_step)."""

    def __init__(self, out: Path, label: str, test_env: LastObservation, T: int, epoch_steps: int,
                 epochs: int, seed: int, rows: list[dict]):
        self.out, self.label, self.test_env, self.T = out, label, test_env, T
        self.epoch_steps, self.epochs = epoch_steps, epochs
        self.wall = float(rows[-1]["wall_time_s"]) if rows else 0.0
        self.test_rng = np.random.default_rng(seed + 1)
        for _ in rows:   # the test seeds of the epochs already run
            self.test_rng.integers(0, 2**31 - 1, TEST_EPISODES)
        self.start = time.perf_counter()

    def __call__(self, model) -> None:
        if model.num_timesteps % self.epoch_steps:   # called at every env step
            return
        from scape.learner.rollout import mean_metrics

        seeds = self.test_rng.integers(0, 2**31 - 1, TEST_EPISODES)
        ev = mean_metrics(_episodes(model, self.test_env, self.T, seeds), "eval_")
        now = time.perf_counter()
        self.wall += now - self.start
        self.start = now
        epoch = model.num_timesteps // self.epoch_steps
        _append_row(self.out / "metrics.csv", {
            "epoch": epoch, "stage": 1, "env_steps": model.num_timesteps,
            "wall_time_s": round(self.wall, 3),
            **{k: ev[k] for k in ("eval_task_success", "eval_safety_success", "eval_overall_success")},
            **{k: ev["eval_" + k] for k in ("mean_force_est", "mean_force_true", "mean_k", "mean_k_lim")}})
        print(f"{self.label}: epoch {epoch}/{self.epochs}, {model.num_timesteps} env steps, "
              f"{self.wall:.0f} s, test overall {ev['eval_overall_success']:.2f}", flush=True)
        if epoch % CHECKPOINT_EVERY == 0 or epoch == self.epochs:
            model.save(self.out / "sac.zip")
            model.save_replay_buffer(self.out / "replay.pkl")


def run(env_name: str, out: Path, steps: int, seed: int, resume: bool, cycles: int = CYCLES,
        eval_episodes: int = EVAL_EPISODES) -> dict:
    from stable_baselines3.common.callbacks import BaseCallback

    from scape.learner.rollout import evaluation_summary
    from scape.learner.trainer import _episode_length
    from scape.run_dir import eval_to_json
    from scape.tasks import get_task

    task = get_task(env_name)
    train_env, test_env = task.make("stiffness", True), LastObservation(task.make("stiffness", True))
    T = _episode_length(train_env, task.name)
    epoch_steps = cycles * T
    epochs = max(1, steps // epoch_steps)
    out.mkdir(parents=True, exist_ok=True)
    model, rows = _start_or_resume(out, task.name, train_env, epochs * epoch_steps, seed, T, resume)
    (out / "config.json").write_text(json.dumps({"train": {
        "env": task.name, "method": METHOD, "seed": seed, "steps": epochs * epoch_steps,
        "cycles": cycles, "test_episodes": TEST_EPISODES, "threads": 1},
        "peer": "stable-baselines3 SAC + HerReplayBuffer (bench/peers/sac_her.py)"}, indent=2) + "\n")
    every_epoch = _EveryEpoch(out, f"{METHOD} {task.name} seed {seed}", test_env, T, epoch_steps,
                              epochs, seed, rows)

    class EveryEpoch(BaseCallback):
        def _on_step(self) -> bool:
            every_epoch(self.model)
            return True

    remaining = epochs * epoch_steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=EveryEpoch(), reset_num_timesteps=False)
    summary = evaluation_summary(_episodes(model, test_env, T,
                                           range(EVAL_SEED, EVAL_SEED + eval_episodes)), T)
    result = eval_to_json({**summary, "seed": EVAL_SEED, "meta": {"env": task.name, "method": METHOD}},
                          int(model.num_timesteps))
    (out / "eval.json").write_text(json.dumps(result, indent=2) + "\n")
    train_env.close()
    test_env.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="nufingers", help="task (default nufingers)")
    parser.add_argument("--out", required=True, help="run directory to write")
    parser.add_argument("--steps", type=int, default=100_000, help="env steps (default 1e5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    parser.add_argument("--cycles", type=int, default=CYCLES,
                        help=f"episodes per epoch (default {CYCLES}, as scape-train)")
    parser.add_argument("--eval-episodes", type=int, default=EVAL_EPISODES,
                        help=f"episodes of the final evaluation (default {EVAL_EPISODES})")
    args = parser.parse_args()
    for name in ("steps", "cycles", "eval_episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch
    torch.set_num_threads(1)
    try:
        from scape.tasks import UnknownTaskError
        result = run(args.env, Path(args.out), args.steps, args.seed, args.resume, args.cycles,
                     args.eval_episodes)
    except (ModuleNotFoundError, UnknownTaskError) as error:
        sys.exit(f"peers/sac_her.py: {error}")
    o = result["overall"]
    print(f"{METHOD} {args.env} seed {args.seed}: {result['env_steps']} env steps, overall "
          f"{o['rate']:.2f} [{o['low']:.2f}, {o['high']:.2f}] on {result['episodes']} episodes")


if __name__ == "__main__":
    main()
