"""``scape-demos``: write scripted position-control demonstrations of a task to an ``.npz`` file.

    scape-demos --env nufingers --n 25 --out demos/nufingers_position.npz [--augment]
    scape-demos --env block --n 25 --out demos/block_position.npz
    scape-demos --env nufingers-stiff --stiffness 0.004 --out demos/nufingers-stiff_k0.004.npz
    scape-demos --env block --env-kwargs goal_includes_force=true --out demos/block_goal-force.npz

``--stiffness K`` is a diagnostic beside the paper's augmentation: the same script, recorded in
stiffness control with k held at K k_max (docs/nufingers_env.md, Demonstrations).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    from scape.tasks import DEFAULT_TASK, get_task, task_names

    parser = argparse.ArgumentParser(prog="scape-demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=DEFAULT_TASK, choices=task_names(),
                        help=f"task (default {DEFAULT_TASK})")
    parser.add_argument("--n", type=_positive_int, default=25,
                        help="number of successful demos (default 25)")
    parser.add_argument("--out", required=True, help="output .npz file")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first attempt (default 0)")
    parser.add_argument("--uncertainties", action="store_true",
                        help="record with observation noise, kicks and control failures (default off)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--augment", action="store_true",
                        help="write the stiffness-control augmentation (k = k_lim = k_max) instead")
    source.add_argument("--stiffness", type=float, metavar="K",
                        help="record the script in stiffness control with k held at K k_max, "
                             "0 < K <= 1 (a diagnostic, not the paper's augmentation)")
    parser.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE",
                        help="env options (as scape-train --env-kwargs; a run refuses demos "
                             "recorded with other options)")
    args = parser.parse_args(argv)
    if args.stiffness is not None and not 0.0 < args.stiffness <= 1.0:
        parser.error(f"--stiffness must be in (0, 1] (a fraction of k_max), got {args.stiffness:g}")

    from scape.demos import augment_to_stiffness, save_demos
    from scape.tasks.env_options import EnvOptionError, check_env_kwargs, parse_env_kwargs

    task = get_task(args.env)
    try:
        env_kwargs = parse_env_kwargs(task, args.env_kwargs)
        check_env_kwargs(task, env_kwargs)
    except EnvOptionError as error:
        parser.error(str(error))
    try:
        demos = task.record_demos(args.n, args.seed, args.uncertainties,
                                  held_stiffness=args.stiffness, **env_kwargs)
    except (RuntimeError, ValueError) as error:
        print(f"scape-demos: error: {error}", file=sys.stderr)
        return 2
    if args.augment:
        demos = augment_to_stiffness(demos)
    try:
        path = save_demos(args.out, demos)
    except OSError as error:
        print(f"scape-demos: error: cannot write {args.out}: {error.strerror}", file=sys.stderr)
        return 2
    attempts = demos.metadata["attempts"]
    safe = float(np.mean(demos.info["is_safe"]))
    print(f"wrote {len(demos)} {demos.metadata['control']}-control demos of {task.gym_id} to {path} "
          f"({len(demos)}/{attempts} scripted attempts succeeded; safe steps {safe:.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
