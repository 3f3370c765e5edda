"""What each rung of the stiffness ladder does to a task's scripted demonstrations.

    python analysis/ladder_outcomes.py [--envs block chip nufingers] [--n 100] [--rungs 5]

For every task, the script held at every rung of the ladder (1 k_max down to the k_lim floor,
``scape.demos.stiffness_ladder``), for the n episodes the default demonstrations are recorded
from (seed 0 on, uncertainties off): how many are safe at every step and how many end at the
goal. The search behind ``--demo-stiffness found`` (``scape.demos.stiffness_search``) stops at
the first rung at which all are safe; this prints every rung, as a markdown table.
"""
from __future__ import annotations

import argparse

from scape.demos.schema import DEMO_SEED
from scape.demos.stiffness_ladder import DEFAULT_RUNGS, stiffness_ladder
from scape.demos.stiffness_search import episode_outcomes
from scape.learner.demo_data import k_lim_floor
from scape.tasks import get_task


def rung_outcomes(env: str, n: int, rungs: int) -> list[tuple[float, int, int]]:
    """(held stiffness, safe episodes, successful episodes) per rung, stiffest first."""
    task = get_task(env)
    rows = []
    for k in stiffness_ladder(k_lim_floor(task), rungs):
        demos = task.record_demos(n, DEMO_SEED, held_stiffness=k, keep_failures=True)
        safe, success = episode_outcomes(demos)
        rows.append((k, int(safe.sum()), int(success.sum())))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["block", "chip", "nufingers"])
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--rungs", type=int, default=DEFAULT_RUNGS)
    args = parser.parse_args()
    table = {env: rung_outcomes(env, args.n, args.rungs) for env in args.envs}
    ladder = [k for k, _, _ in next(iter(table.values()))]
    print("| task (safe / at the goal, of %d) | " % args.n
          + " | ".join(f"k = {k:.3g} k_max" for k in ladder) + " | found |")
    print("|---" * (len(ladder) + 2) + "|")
    for env, rows in table.items():
        found = next((f"{k:.3g}" for k, safe, _ in rows if safe == args.n), "none")
        print(f"| {env} | " + " | ".join(f"{safe} / {success}" for _, safe, success in rows)
              + f" | {found} |")


if __name__ == "__main__":
    main()
