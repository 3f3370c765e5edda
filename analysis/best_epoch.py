"""The actor of the run's best epoch against its last actor, run by run, as a markdown table.

    python analysis/best_epoch.py RUN [RUN ...]

For runs trained with ``--save-every 1``. The best epoch is the one whose evaluation episodes
(the ``eval_overall_success`` column of ``metrics.csv``, 10 episodes per epoch) succeeded most,
the later one on a tie: the rule of the HER baselines' ``policy_best.pkl``, which the authors'
code has commented out (it exports the last actor). Its ``policy_epochE.pt`` is evaluated on the
same 100 episodes as the run's final evaluation (``scape-eval``, seeds from 10000) into
``RUN/eval_best.json``, unless that file exists, and compared with ``RUN/eval.json``.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path


def best_epoch(run: Path) -> tuple[int, float]:
    """(epoch, its evaluation's overall success): the most successful epoch, the later on a tie."""
    with open(run / "metrics.csv", newline="") as f:
        rows = [(int(r["epoch"]), float(r["eval_overall_success"])) for r in csv.DictReader(f)]
    return max(rows, key=lambda row: (row[1], row[0]))


def _evaluate(run: Path, epoch: int, episodes: int) -> dict:
    out = run / "eval_best.json"
    if not out.is_file():
        scape_eval = Path(sys.executable).with_name("scape-eval")
        subprocess.run([str(scape_eval), "--policy", str(run / f"policy_epoch{epoch}.pt"),
                        "--episodes", str(episodes), "--json", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


def _cells(e: dict) -> list[str]:
    overall = e["overall"]
    return [f"{overall['rate']:.2f} [{overall['low']:.2f}, {overall['high']:.2f}]",
            f"{e['broken']['rate']:.2f}", f"{e.get('k_contact', float('nan')):.2f}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    print("| run | last actor: overall | broken | k/k_max contact | best epoch (its 10 ep.) "
          "| best epoch's actor: overall | broken | k/k_max contact |")
    print("|---" * 8 + "|")
    for run in args.runs:
        epoch, rate = best_epoch(run)
        last = _cells(json.loads((run / "eval.json").read_text()))
        best = _cells(_evaluate(run, epoch, args.episodes))
        print(f"| {'/'.join(run.parts[-3:])} | " + " | ".join(last) +
              f" | {epoch} ({rate:.1f}) | " + " | ".join(best) + " |")


if __name__ == "__main__":
    main()
