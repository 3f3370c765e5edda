"""The stiffness of a run's evaluation episodes in its good and its bad epochs, as a markdown table.

    python analysis/epoch_stiffness.py RUN [RUN ...]

From each run's ``metrics.csv`` (10 evaluation episodes per epoch): the mean k / k_max of the
epochs whose evaluation reached the goal in at least 90 % of the episodes, and of those that
reached it in at most 50 %, with the number of epochs of each. ``mean_k`` is in N/m (or the
task's unit); k_max is read from the run's policy metadata.
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import torch


def _k_max(run: Path) -> float:
    policy = torch.jit.load(str(run / "policy.pt"))
    return float(json.loads(policy.metadata_json)["k_max"])


def _mean(values: list[float]) -> str:
    return f"{sum(values) / len(values):.2f}" if values else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    args = parser.parse_args()
    print("| run | epochs at the goal >= 90 % | their k/k_max | epochs <= 50 % | their k/k_max |")
    print("|---" * 5 + "|")
    for run in args.runs:
        k_max = _k_max(run)
        with open(run / "metrics.csv", newline="") as f:
            rows = [(float(r["eval_task_success"]), float(r["mean_k"]) / k_max)
                    for r in csv.DictReader(f)]
        good = [k for task, k in rows if task >= 0.9]
        bad = [k for task, k in rows if task <= 0.5]
        print(f"| {'/'.join(run.parts[-3:])} | {len(good)} | {_mean(good)} | {len(bad)} | "
              f"{_mean(bad)} |")


if __name__ == "__main__":
    main()
