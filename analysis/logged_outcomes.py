"""The evaluations a run logged per epoch (10 episodes each), averaged over windows of epochs,
with the final 100-episode evaluation beside them, one markdown row per group of seeds.

    python analysis/logged_outcomes.py runs/screen/block/default runs/screen/block/unc \
        --windows 1-10 11-20 21-30 31-50

Each argument is a folder of a variant's runs (``scape_s0``, ``scape_s1``, ...); a cell is the
mean of ``eval_overall_success`` over the window's epochs, per seed (``s0 / s1 / s2``). Cheaper
than re-evaluating every epoch's actor (``analysis/epoch_outcomes.py``), and noisier: a window of
10 epochs pools 100 episodes of a changing policy.
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def window(text: str) -> tuple[int, int]:
    first, _, last = text.partition("-")
    return int(first), int(last or first)


def logged(run: Path) -> dict[int, float]:
    with open(run / "metrics.csv") as f:
        return {int(r["epoch"]): float(r["eval_overall_success"]) for r in csv.DictReader(f)}


def final(run: Path) -> str:
    path = run / "eval.json"
    if not path.is_file():
        return "-"
    return f"{json.loads(path.read_text())['overall']['rate']:.2f}"


def cell(runs: list[Path], first: int, last: int) -> str:
    values = []
    for run in runs:
        epochs = [v for e, v in logged(run).items() if first <= e <= last]
        values.append(f"{sum(epochs) / len(epochs):.2f}" if epochs else "-")
    return " / ".join(values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="+", type=Path)
    parser.add_argument("--windows", nargs="+", type=window, default=[(1, 10), (11, 20), (21, 30), (31, 50)])
    parser.add_argument("--method", default="scape")
    args = parser.parse_args()
    print("| runs | " + " | ".join(f"epochs {a}-{b}" for a, b in args.windows) + " | 100 ep. |")
    print("|---" * (len(args.windows) + 2) + "|")
    for variant in args.variants:
        runs = sorted(variant.glob(f"{args.method}_s*"), key=lambda p: int(p.name.rsplit("s", 1)[1]))
        runs = [r for r in runs if (r / "metrics.csv").is_file()]
        cells = [cell(runs, a, b) for a, b in args.windows]
        print(f"| {variant} | " + " | ".join(cells) + " | " + " / ".join(final(r) for r in runs) + " |")


if __name__ == "__main__":
    main()
