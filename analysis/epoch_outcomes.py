"""The kept actors of a run's epochs, each evaluated as the final policy is, as a markdown table.

    python analysis/epoch_outcomes.py RUN [RUN ...] --epochs 1 5 10 15 20 30 40 50

For runs trained with ``--save-every 1`` (or any N whose multiples are asked for). Each
``policy_epochE.pt`` is evaluated on the 100 episodes of the final evaluation (``scape-eval``,
seeds from 10000) into ``RUN/eval_epochE.json``, unless that file exists; the table gives the
overall success per epoch and the mean Q the run logged at that epoch: how the policy's quality
follows the critic's returns.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path


def evaluate(run: Path, epoch: int, episodes: int) -> dict | None:
    """The evaluation of epoch ``epoch``'s actor (made when missing), None without its file."""
    policy, out = run / f"policy_epoch{epoch}.pt", run / f"eval_epoch{epoch}.json"
    if not policy.is_file():
        return None
    if not out.is_file():
        scape_eval = Path(sys.executable).with_name("scape-eval")
        subprocess.run([str(scape_eval), "--policy", str(policy), "--episodes", str(episodes),
                        "--json", str(out)], check=True, stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--epochs", nargs="+", type=int, required=True)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    print("| run | " + " | ".join(f"epoch {e}" for e in args.epochs) + " |")
    print("|---" * (len(args.epochs) + 1) + "|")
    for run in args.runs:
        with open(run / "metrics.csv", newline="") as f:
            mean_q = {int(r["epoch"]): float(r["mean_q"]) for r in csv.DictReader(f)}
        cells = []
        for epoch in args.epochs:
            e = evaluate(run, epoch, args.episodes)
            cells.append("-" if e is None else
                         f"{e['overall']['rate']:.2f} (Q {mean_q.get(epoch, float('nan')):.1f})")
        print(f"| {'/'.join(run.parts[-3:])} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
