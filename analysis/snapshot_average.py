"""A policy whose actor is the mean of a run's kept snapshots (``scape-train --save-every N``):
``--policy-average`` after the fact, from the actors of epochs FIRST..LAST, the normaliser of
LAST (docs/block_env.md, "The exported policy"). Evaluate the file with scape-eval.

    .venv/bin/python analysis/snapshot_average.py RUN --first 30 --last 50 --out avg.pt
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from scape.learner.policy_average import WeightAverage


def snapshots(run: Path, first: int, last: int) -> list[Path]:
    """The run's policy_epochE.pt files with FIRST <= E <= LAST, by epoch."""
    kept = {int(p.stem.removeprefix("policy_epoch")): p for p in run.glob("policy_epoch*.pt")}
    return [kept[e] for e in sorted(kept) if first <= e <= last]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--first", type=int, required=True, help="first epoch averaged")
    parser.add_argument("--last", type=int, required=True, help="last epoch averaged (its normaliser)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    files = snapshots(args.run, args.first, args.last)
    if not files or files[-1].stem != f"policy_epoch{args.last}":
        print(f"{args.run} keeps no policy_epoch{args.last}.pt (train with --save-every)", file=sys.stderr)
        return 2
    average = WeightAverage()
    for path in files:
        average.add(torch.jit.load(str(path)).body)
    policy = torch.jit.load(str(files[-1]))
    policy.body.load_state_dict(average.mean())
    policy.save(str(args.out))
    print(f"{args.out}: the mean of epochs {', '.join(p.stem.removeprefix('policy_epoch') for p in files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
