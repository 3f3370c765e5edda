"""The averaged export against the last actor, run by run, as a markdown table.

    python analysis/export_outcomes.py RUN [RUN ...]

Reads each run's ``eval.json`` (``scape-eval --policy RUN/policy.pt --json ...``: the exported
policy, averaged over the last epochs with ``--policy-average F``) and ``eval_latest.json``
(``scape-eval --policy RUN/policy_latest.pt --json RUN/eval_latest.json``: the last actor) and
prints overall success with its Wilson 95 % interval, the share of episodes that broke the
object and k / k_max in contact for both. Averaging does not change training, so the last
actor's row is what the same run exports with ``--policy-average 0``.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def _cells(path: Path) -> list[str]:
    if not path.is_file():
        return ["-", "-", "-"]
    e = json.loads(path.read_text())
    overall, broken = e["overall"], e["broken"]
    return [f"{overall['rate']:.2f} [{overall['low']:.2f}, {overall['high']:.2f}]",
            f"{broken['rate']:.2f}", f"{e.get('k_contact', float('nan')):.2f}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    args = parser.parse_args()
    print("| run | averaged: overall | broken | k/k_max contact | last actor: overall | broken "
          "| k/k_max contact |")
    print("|---" * 7 + "|")
    for run in args.runs:
        cells = _cells(run / "eval.json") + _cells(run / "eval_latest.json")
        print(f"| {'/'.join(run.parts[-3:])} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
