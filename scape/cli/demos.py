"""``scape-demos``: write scripted position-control demonstrations of a task to an ``.npz`` file.

    scape-demos --env nufingers --n 25 --out demos/nufingers_position.npz [--augment]
    scape-demos --env block --n 25 --out demos/block_position.npz
    scape-demos --env nufingers-stiff --stiffness 0.004 --out demos/nufingers-stiff_k0.004.npz
    scape-demos --env block --n 100 --stiffness found --uncertainties \
        --out demos/block_position_found_n100_unc.npz
    scape-demos --env block --env-kwargs goal_includes_force=true --out demos/block_goal-force.npz

``--stiffness K`` records the same script in stiffness control with k held at K k_max;
``--stiffness found`` at the stiffest rung of the ladder at which every episode is safe; with
``--uncertainties`` (observation noise, kicks, control failures on) that is the file scape-train
makes by default (docs/learner.md, The default method).
"""
from __future__ import annotations

import sys

import numpy as np

from scape.cli import arguments
from scape.cli.signals import command
from scape.demos.schema import DEMO_SEED, PAPER_DEMOS


@command("scape-demos")
def main(argv: list[str] | None = None) -> int:
    from scape.tasks import DEFAULT_TASK, get_task, task_names

    parser = arguments.Parser(prog="scape-demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=DEFAULT_TASK, choices=task_names(),
                        help=f"task (default {DEFAULT_TASK})")
    parser.add_argument("--n", type=arguments.count(1), default=PAPER_DEMOS,
                        help=f"number of successful demos (default {PAPER_DEMOS}, the paper's)")
    parser.add_argument("--out", required=True, type=arguments.output_file_in_new_folder,
                        help="output .npz file (its folder is made when missing)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file")
    parser.add_argument("--seed", type=arguments.seed, default=DEMO_SEED,
                        help=f"seed of the first attempt (default {DEMO_SEED}, as scape-train's own files)")
    parser.add_argument("--uncertainties", action="store_true",
                        help="record with observation noise, kicks and control failures (default off)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--augment", action="store_true",
                        help="write the stiffness-control augmentation (k = k_lim = k_max) instead")
    source.add_argument("--stiffness", type=arguments.held_stiffness("found"), metavar="K|found",
                        help="record the script in stiffness control with k held at K k_max, "
                             "0 < K <= 1, or at the stiffness found by trying the script on the "
                             "ladder (found: what scape-train's default demonstrations are; "
                             "docs/learner.md)")
    parser.add_argument("--explore-stiffness", action="store_true",
                        help="with --stiffness: the script plays the learner's exploration noise "
                             "(that of methods with demonstrations) on its stiffness entries, and "
                             "its held stiffness brings k back (docs/learner.md)")
    parser.add_argument("--env-kwargs", nargs="+", type=arguments.key_value, default=[],
                        metavar="KEY=VALUE",
                        help="env options (as scape-train --env-kwargs; a run refuses demos "
                             "recorded with other options)")
    args = parser.parse_args(argv)
    if args.explore_stiffness and args.stiffness is None:
        parser.error("--explore-stiffness needs --stiffness K|found (position control has no "
                     "stiffness entries)")
    try:
        arguments.refuse_existing("--out", args.out, args.force)
    except arguments.UsageError as error:
        return arguments.fail("scape-demos", error)

    from scape.demos import augment_to_stiffness, save_demos
    from scape.learner.demo_data import record_task_demos
    from scape.tasks.env_options import EnvOptionError, parse_env_kwargs

    task = get_task(args.env)
    try:   # an option out of the env's range is refused when the recorder builds the env
        env_kwargs = parse_env_kwargs(task, args.env_kwargs)
    except EnvOptionError as error:
        return arguments.fail("scape-demos", error)
    try:
        demos = record_task_demos(task, args.n, args.seed, env_kwargs, args.stiffness,
                                  args.uncertainties, _learner_exploration() if
                                  args.explore_stiffness else None)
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
    for rung in demos.metadata.get("stiffness_search", []):
        print(f"  k = {rung['stiffness']:.3g} k_max: {rung['safe']}/{rung['episodes']} episodes "
              f"safe, {rung['successes']} at the goal")
    if "stiffness_search" in demos.metadata:
        print(f"held stiffness found: {demos.metadata['held_stiffness']:.3g} k_max")
    return 0


def _learner_exploration() -> tuple[float, float]:
    """(Gaussian std, share of random actions) of the learner's exploration with demonstrations."""
    from scape.learner.presets import Stage

    stage = Stage()
    return stage.noise_eps, stage.random_eps


if __name__ == "__main__":
    sys.exit(main())
