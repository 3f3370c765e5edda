"""Which demonstration rows the Q-filter lets through, in a run's last checkpoint.

    python analysis/q_filter_rows.py RUN [--rows 20000] [--seed 0]

RUN is a run directory of scape-train (config.json and checkpoint.pt; a finished run or a
stopped one). Demonstration rows are drawn as the trainer draws its cloning half (uniform over
episodes and steps, HER "future" relabelling with the run's probability), and for each the
filter's comparison Q(s, a_demo) > Q(s, pi(s)) is made with the run's critic (the one
``--q-filter-critic`` names). The pass rate is split by
- the goal: the recorded goal, or a relabelled one; a relabelled goal is "already met" when the
  achieved goal of that step is within the task's distance threshold of it (the object does not
  have to move for it);
- the phase of the demonstration: before the object has moved 1 cm from where the episode
  started, or after.
Per group: the share of the rows, the pass rate, the mean Q(s, a_demo), the mean and the median
margin Q(s, pi(s)) - Q(s, a_demo) and the mean distance between the two actions (Euclidean, in
the action space [-1, 1]^n). The margins compare with the critic's RMS TD error, the root of the
last epoch's ``critic_loss`` in metrics.csv, printed first. The pass rates are those of the plain
comparison, also for a run trained with ``--q-filter-margin``, made by the critic as it is now on
every demonstration row; ``bc_filter_pass`` in metrics.csv is the run's own filter over the rows
of each epoch's batches.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np
import torch

MOVED = 0.01   # m: the object has moved


def _trainer(run: Path):
    from scape.learner.trainer import Trainer, TrainError

    try:
        trainer = Trainer.restore(run)
    except TrainError as error:
        raise SystemExit(f"q_filter_rows: error: {error}")
    if trainer.demo_buffer is None:
        raise SystemExit(f"q_filter_rows: error: the run in {run} has no demonstrations")
    return trainer


def _last_td_error(run: Path) -> float:
    with open(run / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return math.sqrt(float(rows[-1]["critic_loss"])) if rows else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a scape-train run directory")
    parser.add_argument("--rows", type=int, default=20000, help="rows drawn (default 20000)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.rows < 1:
        parser.error("--rows must be at least 1")

    import scape  # noqa: F401  (registers the envs)

    trainer = _trainer(args.run)
    buf, agent, rng = trainer.demo_buffer, trainer.agent, np.random.default_rng(args.seed)
    ep = rng.integers(0, buf.size, args.rows)
    t, her, future_t = buf.relabel_indices(rng, args.rows, buf.T, trainer.future_p)
    g = np.where(her[:, None], buf.ag[ep, future_t], buf.g[ep, t])
    threshold = float(trainer.env.unwrapped.distance_threshold)
    met = her & (np.linalg.norm(buf.ag[ep, t, :3] - g[:, :3], axis=-1) < threshold)
    moved = np.linalg.norm(buf.ag[ep, t, :3] - buf.ag[ep, 0, :3], axis=-1) > MOVED

    o, gt, u = (torch.from_numpy(a) for a in (buf.obs[ep, t], g.astype(np.float32), buf.u[ep, t]))
    critic = agent.critic2 if agent.cfg.filter_critic == "second" else agent.critic
    with torch.no_grad():
        x = agent.inputs(o, gt)
        q_demo = critic(x, u).squeeze(-1).numpy()
        pi = agent.policy(o, gt)
        q_pi = critic(x, pi).squeeze(-1).numpy()
    passed = q_demo > q_pi   # DDPGBC.clone_mask's comparison, made whether the run filters or not
    margin = q_pi - q_demo
    gap = np.linalg.norm(pi.numpy() - buf.u[ep, t], axis=-1)

    filters = "" if agent.cfg.q_filter else " (the run does not filter: what the filter would pass)"
    print(f"{args.run}: epoch {trainer.epoch}, {args.rows} demonstration rows, "
          f"{agent.cfg.filter_critic} critic, HER probability {trainer.future_p:.2f}{filters}")
    print(f"the critic's RMS TD error in the last epoch (metrics.csv critic_loss): "
          f"{_last_td_error(args.run):.3f}")
    print(f"{'rows':<34} {'share':>6} {'pass':>6} {'Q demo':>8} {'margin':>8} {'median':>8} "
          f"{'|pi - a_demo|':>14}")
    groups = [("all", np.ones_like(passed)),
              ("recorded goal", ~her),
              ("relabelled goal", her),
              ("relabelled, already met", met),
              ("relabelled, not met", her & ~met),
              ("recorded goal, before it moved", ~her & ~moved),
              ("recorded goal, after it moved", ~her & moved)]
    for name, mask in groups:
        if mask.any():
            print(f"{name:<34} {mask.mean():6.2f} {passed[mask].mean():6.2f} "
                  f"{q_demo[mask].mean():8.2f} {margin[mask].mean():8.3f} "
                  f"{np.median(margin[mask]):8.3f} {gap[mask].mean():14.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
