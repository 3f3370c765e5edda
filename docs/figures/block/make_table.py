"""Writes the Block results table (markdown) from run directories; nothing in it is typed by hand.

    .venv/bin/python docs/figures/block/make_table.py runs/block > docs/figures/block/table.md

For every run directory under the given folder: the last epoch of metrics.csv (env steps, wall
time, per-epoch evaluation, exploration safety over all epochs, mean force and k) and, where
present, the 100-episode ``scape-eval`` output saved as ``eval100.txt`` in the run directory.
"""
from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

_RATE = re.compile(r"^\s*(task|safety|overall)\s+success\s+([\d.]+)\s+95% CI \[([\d.]+), ([\d.]+)\]")


def _eval(run: Path) -> dict[str, str]:
    path = run / "eval100.txt"
    out: dict[str, str] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            match = _RATE.match(line)
            if match:
                out[match[1]] = f"{float(match[2]):.2f} [{float(match[3]):.2f}, {float(match[4]):.2f}]"
    return out


def _row(run: Path) -> list[str] | None:
    metrics = run / "metrics.csv"
    if not metrics.is_file():
        return None
    rows = list(csv.DictReader(metrics.open()))
    if not rows:
        return None
    cfg = json.loads((run / "config.json").read_text())["train"]
    last = rows[-1]
    explore_safety = min(float(r["explore_safety_success"]) for r in rows)
    ev = _eval(run)
    return [cfg["method"], str(cfg["seed"]), last["env_steps"], f"{float(last['wall_time_s']):.0f}",
            ev.get("task", "-"), ev.get("safety", "-"), ev.get("overall", "-"),
            f"{float(last['eval_overall_success']):.2f}", f"{explore_safety:.2f}",
            f"{float(last['mean_force_est']):.0f}", f"{float(last['mean_force_true']):.0f}",
            f"{float(last['mean_k']):.0f}", last["regulator_source"]]


def main(folder: str) -> None:
    header = ["method", "seed", "env steps", "wall s", "task (100 ep.)", "safety (100 ep.)",
              "overall (100 ep.)", "last epoch overall (10 ep.)", "min exploration safety",
              "mean F_est N", "mean F_true N", "mean k", "regulator"]
    rows = [r for r in (_row(run) for run in sorted(Path(folder).iterdir()) if run.is_dir()) if r]
    order = ["scape", "position", "rl", "il", "il-ir", "il-qf", "hybrid"]
    rows.sort(key=lambda r: (order.index(r[0]) if r[0] in order else 99, int(r[1])))
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "runs/block")
