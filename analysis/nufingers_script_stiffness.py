"""How the scripted NuFingers demonstration fares at a held stiffness, against position control.

    python analysis/nufingers_script_stiffness.py [--env nufingers-stiff] [--episodes 40] [--seed 0]
                                                  [--stiffness 1 0.3 0.1 0.03] [--no-uncertainties]

Runs ``NuFingersDemoScript`` (the position-control demonstrations SCAPE clones) from reset(seed),
reset(seed + 1), ... of the task's training env (domain randomisation on; the uncertainties on
unless ``--no-uncertainties``): first in position control (what the demonstrations record), then in
stiffness control with k driven to K k_max in the first steps and held there (k_lim stays at k_max),
for each K. Prints, per condition, the episodes that end at the goal (task), that never broke the
object (safe: peak filtered grasp force below the fragility threshold), both (overall) and the
median peak force. On the stiff servo this says whether the demonstrations could be safe at a lower
stiffness, i.e. whether their k = k_max augmentation is what makes them crush the object.
"""
from __future__ import annotations

import argparse

import numpy as np

from scape.demos import HeldStiffness
from scape.tasks import get_task
from scape.tasks.nufingers.demos import NuFingersDemoScript


def run_episode(env, seed: int, stiffness: float | None) -> tuple[bool, bool, float]:
    """(task success, safe, peak filtered grasp force N) of one scripted episode."""
    script = NuFingersDemoScript()
    act = (script if stiffness is None else HeldStiffness(script, stiffness)).start()
    obs, info = env.reset(seed=seed)
    peak, terminated, truncated = 0.0, False, False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(act(obs, info))
        peak = max(peak, info["force_true_peak"])
    return bool(info["is_success"]), bool(info["is_safe"]), peak


def condition_row(task, control: str, stiffness: float | None, episodes: int, seed: int,
                  uncertainties: bool) -> str:
    env = task.make(control, True, uncertainties=uncertainties)
    results = [run_episode(env, seed + i, stiffness) for i in range(episodes)]
    env.close()
    task_ok = sum(r[0] for r in results)
    safe = sum(r[1] for r in results)
    overall = sum(r[0] and r[1] for r in results)
    label = "position control" if stiffness is None else f"k = {stiffness:g} k_max"
    return (f"| {label} | {task_ok}/{episodes} | {safe}/{episodes} | {overall}/{episodes} | "
            f"{np.median([r[2] for r in results]):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="nufingers-stiff", help="a NuFingers task")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--stiffness", type=float, nargs="+", default=[1.0, 0.3, 0.1, 0.03],
                        help="held stiffness levels, as fractions of k_max")
    parser.add_argument("--no-uncertainties", action="store_true")
    args = parser.parse_args()
    if args.episodes < 1 or any(not 0.0 < k <= 1.0 for k in args.stiffness):
        parser.error("--episodes must be at least 1 and every --stiffness in (0, 1]")
    task = get_task(args.env)
    print(f"{task.name}: {args.episodes} scripted episodes per condition from seed {args.seed}, "
          f"uncertainties {'off' if args.no_uncertainties else 'on'}")
    print("| condition | task | safe | overall | median peak force N |\n|---|---|---|---|---|")
    conditions = [("position", None)] + [("stiffness", k) for k in args.stiffness]
    for control, stiffness in conditions:
        print(condition_row(task, control, stiffness, args.episodes, args.seed,
                            not args.no_uncertainties), flush=True)


if __name__ == "__main__":
    main()
