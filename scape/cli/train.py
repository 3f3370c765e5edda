"""``scape-train``: train a SCAPE policy (or one of the paper's baselines) into a run directory.

    scape-train --env nufingers [--method scape] [--seed 0] [--steps 100000] [--out runs/...]
                [--demos demos/nufingers_position.npz] [--resume] [--device cpu] [--threads 1]
                [--matmul auto|float32|bfloat16] [--no-compile]

The run directory gets config.json, metrics.csv, TensorBoard events, checkpoint.pt (every epoch)
and policy.pt (TorchScript). ``--resume`` continues a stopped run from its last checkpoint with the
configuration stored in the run directory.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    from scape.learner.presets import METHODS

    p = argparse.ArgumentParser(prog="scape-train", description="Train SCAPE (DDPG + HER + BC).")
    p.add_argument("--env", default="nufingers",
                   help="environment: nufingers (default) or nufingers-stiff (stiff-servo variant)")
    p.add_argument("--method", default="scape", help="preset: " + ", ".join(METHODS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=100_000,
                   help="exploration env steps per stage (default 1e5; epochs = steps // (cycles*T))")
    p.add_argument("--epochs", type=int, default=0, help="number of epochs (overrides --steps)")
    p.add_argument("--cycles", type=int, default=20, help="cycles per epoch (default 20)")
    p.add_argument("--batches", type=int, default=40, help="gradient steps per cycle (default 40)")
    p.add_argument("--test-episodes", type=int, default=10, help="evaluation episodes per epoch")
    p.add_argument("--out", default=None, help="run directory (default runs/ENV_METHOD_sSEED)")
    p.add_argument("--demos", default="", help="demonstration file (made there when absent; "
                   "default demos/ENV_position.npz)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--device", default="cpu", help="torch device (cpu)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (default 1: the networks are small, see docs/learner.md)")
    p.add_argument("--matmul", default="auto", choices=["auto", "float32", "bfloat16"],
                   help="precision of the layers' matrix products in the gradient step (default "
                        "auto: bfloat16 on CPUs with AMX, else float32; docs/learner.md)")
    p.add_argument("--no-compile", action="store_true",
                   help="run the gradient step uncompiled (default: torch.compile it, about 20 s "
                        "at the start, then 1.2-1.6x faster steps; falls back by itself where it "
                        "fails)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def passive_openmp() -> None:
    """Let idle OpenMP threads sleep instead of spinning (before torch loads).

    Matters only with --threads > 1: spinning workers on a 2-core machine that is also busy elsewhere
    (the env, another seed, a compiler) run about ten times slower than one thread; passive waiting
    keeps them at least as fast as one thread. A value the user set wins.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def main(argv: list[str] | None = None) -> int:
    passive_openmp()
    from scape.learner.trainer import TrainConfig, Trainer, TrainError

    args = _parser().parse_args(argv)
    out = Path(args.out or f"runs/{args.env}_{args.method}_s{args.seed}")
    try:
        if args.resume:
            cfg_file = out / "config.json"
            if not cfg_file.is_file():
                raise TrainError(f"{out} holds no run to resume (no config.json)")
            try:
                cfg = TrainConfig.from_dict(json.loads(cfg_file.read_text())["train"])
            except (ValueError, KeyError, TypeError):
                raise TrainError(f"{cfg_file} is damaged; start a new run") from None
        else:
            cfg = TrainConfig(env=args.env, method=args.method, seed=args.seed, steps=args.steps,
                              epochs=args.epochs, cycles=args.cycles, batches=args.batches,
                              test_episodes=args.test_episodes, demos=args.demos,
                              threads=args.threads, device=args.device, matmul_dtype=args.matmul,
                              compile=not args.no_compile)
            if cfg.steps <= 0 or cfg.cycles <= 0 or cfg.batches < 0 or cfg.test_episodes <= 0:
                raise TrainError("--steps, --cycles and --test-episodes must be positive")
        trainer = Trainer(out, cfg, progress=not args.no_progress, resume=args.resume)
        row = trainer.train()
    except TrainError as error:
        print(f"scape-train: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"scape-train: interrupted; continue with: scape-train --out {out} --resume",
              file=sys.stderr)
        return 130
    if row:
        print(f"done: {row['epoch']} epochs, {row['env_steps']} env steps, "
              f"{row['wall_time_s']:.0f} s; eval task {row['eval_task_success']:.2f}, "
              f"safety {row['eval_safety_success']:.2f}, overall {row['eval_overall_success']:.2f}; "
              f"policy: {out / 'policy.pt'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
