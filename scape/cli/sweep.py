"""``scape-sweep``: train and evaluate a grid of envs x methods x seeds on Ray.

    scape-sweep --envs nufingers --methods scape position --seeds 0 1 2 [--workers 8]
                [--steps N | --epochs N] [--out runs] [--address HOST:PORT | --netns]
                [--eval-episodes 100] [--variants NAME:OPTIONS ...] [-- MORE scape-train OPTIONS]

Each trial is one run directory ``OUT/<env>/<method>_s<seed>``: ``scape-train`` into it, then
``scape-eval --episodes 100 --json`` into ``eval.json`` and ``eval.txt`` beside it. Started again,
the same command skips finished trials and resumes unfinished ones from their checkpoints
(docs/sweeps.md). ``--netns`` runs the embedded Ray cluster inside a private network namespace with
only loopback up (``make sweep ARGS=...`` does this).
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from scape.cli import arguments
from scape.cli.signals import command, exit_status


def _parser() -> argparse.ArgumentParser:
    p = arguments.Parser(
        prog="scape-sweep", description="Train and evaluate envs x methods x seeds on Ray.",
        epilog="Options after -- go to every new trial's scape-train (e.g. -- --cycles 5 "
               "--no-compile).")
    p.add_argument("--envs", nargs="+", required=True, help="tasks (scape-train --env)")
    p.add_argument("--methods", nargs="+", required=True, help="presets (scape-train --method)")
    p.add_argument("--seeds", nargs="+", type=arguments.seed, required=True, help="seeds")
    p.add_argument("--variants", nargs="+", type=arguments.variant, default=None,
                   metavar="NAME:OPTIONS",
                   help="a configuration axis: named sets of scape-train options, e.g. "
                        "'authors:--env-kwargs goal_includes_force=true force_estimate=commanded'; "
                        "each trial of a variant lives in OUT/ENV/NAME/METHOD_sSEED, its "
                        "demonstrations in DEMOS/ENV_NAME.npz")
    p.add_argument("--workers", type=arguments.workers, default=1,
                   help="exploration workers per trial (scape-train --workers; default 1); also "
                        "the CPUs each trial asks Ray for")
    p.add_argument("--steps", type=arguments.count(0), default=None, help="scape-train --steps for every trial")
    p.add_argument("--epochs", type=arguments.count(0), default=None, help="scape-train --epochs for every trial")
    p.add_argument("--out", type=arguments.output_dir, default="runs", help="root of the run directories (default runs)")
    p.add_argument("--demos", type=arguments.output_dir, default=None,
                   help="folder of the demonstration files ENV_position.npz, made there when "
                        "absent (default OUT/demos)")
    p.add_argument("--eval-episodes", type=arguments.count(1), default=100,
                   help="episodes of the final evaluation (default 100)")
    p.add_argument("--address", default=None,
                   help="join an existing Ray cluster (HOST:PORT, ray://HOST:PORT or auto); "
                        "default: an embedded local cluster")
    p.add_argument("--cpus", type=arguments.count(1), default=None,
                   help="CPUs of the embedded cluster (default: all of this machine)")
    p.add_argument("--netns", action="store_true",
                   help="run inside a new network namespace with only loopback up (embedded "
                        "cluster only; needs root or unprivileged user namespaces)")
    return p


def _refuse_own_options(options: list[str], where: str) -> None:
    from scape.sweep.trials import OWN_OPTIONS, SweepError

    for option in options:
        if option.split("=", 1)[0] in OWN_OPTIONS:
            raise SweepError(f"{option.split('=', 1)[0]} {where} is set by scape-sweep itself")


def trial_config(trial, train_options: tuple[str, ...] = ()) -> dict:
    """The TrainConfig fields a new trial's scape-train resolves from its options (the sweep's
    pass-through ones, then its variant's) and the library's defaults: what decides its
    demonstrations and which method options it uses."""
    from scape.cli.train import _given
    from scape.cli.train import _parser as train_parser
    from scape.learner.configuration import resolve_train_config
    from scape.sweep.trials import SweepError
    from scape.tasks import get_task
    from scape.tasks.env_options import EnvOptionError, parse_env_kwargs

    args, _ = train_parser().parse_known_args([*train_options, *trial.variant.options])
    args.env, args.method, args.seed = trial.env, trial.method, trial.seed
    try:
        args.env_kwargs = parse_env_kwargs(get_task(trial.env), args.env_kwargs or [])
    except EnvOptionError as error:
        where = f"--variants {trial.variant.name}: " if trial.variant.name else ""
        raise SweepError(f"{where}{error}") from None
    return resolve_train_config(_given(args), args.paper)


def _check_variants(trials: list, train_options: list[str]) -> None:
    """Each trial's options as its scape-train would read them: unknown options, env options
    the env refuses and method options that do not apply to the method are refused here, before
    Ray starts."""
    from scape.cli.train import _parser as train_parser
    from scape.learner.presets import METHODS
    from scape.learner.trainer import TrainConfig, TrainError, check_method_options
    from scape.sweep.trials import SweepError
    from scape.tasks import get_task
    from scape.tasks.env_options import EnvOptionError, check_env_kwargs

    for variant in {t.variant for t in trials if t.variant.name}:
        _refuse_own_options(list(variant.options), f"in --variants {variant.name}")
        try:
            unknown = train_parser().check_known([*train_options, *variant.options])
        except arguments.UsageError as error:
            raise SweepError(f"--variants {variant.name}: {error}") from None
        if unknown:
            raise SweepError(f"--variants {variant.name}: scape-train does not know {' '.join(unknown)}")
    checked_envs = set()
    for trial in trials:
        where = f" (--variants {trial.variant.name})" if trial.variant.name else ""
        fields = trial_config(trial, tuple(train_options))
        env_kwargs = fields.get("env_kwargs") or {}
        key = (trial.env, tuple(sorted(env_kwargs.items())))
        try:
            if env_kwargs and key not in checked_envs:
                check_env_kwargs(get_task(trial.env), env_kwargs)
                checked_envs.add(key)
            config = TrainConfig(**fields)
            config.check()
            check_method_options(config, METHODS[trial.method])
        except (EnvOptionError, TrainError, TypeError) as error:
            raise SweepError(f"{trial.name}{where}: {error}") from None


def _check_demo_files(trials: list, states: dict, folder: Path, configs: dict) -> None:
    """The demonstration files that new trials will clone and that exist already in ``folder``,
    read as their scape-train will read them, before Ray starts."""
    from scape.input_files import InputFileError, read_demos
    from scape.learner.presets import METHODS
    from scape.sweep.trials import SweepError, demo_file, demo_options
    from scape.tasks import get_task

    checked = set()
    for trial in trials:
        if states[trial].state != "new" or not any(s.uses_demos
                                                   for s in METHODS[trial.method].stages):
            continue
        env_kwargs, held, n, uncertain = demo_options(configs.get(trial, {}))
        path = demo_file(folder, trial.env, trial.variant, held, n, uncertain)
        if path in checked or not path.exists():
            continue
        try:
            read_demos(path, get_task(trial.env), env_kwargs, held, n, uncertain)
        except InputFileError as error:
            raise SweepError(f"trial {trial.name}: {error}") from None
        checked.add(path)


def _train_options(args: argparse.Namespace, extra: list[str]) -> list[str]:
    """The scape-train options of every new trial, checked against scape-train's parser."""
    from scape.cli.train import _parser as train_parser
    from scape.sweep.trials import SweepError

    _refuse_own_options(extra, "after --")
    options = list(extra)
    for name in ("steps", "epochs"):
        value = getattr(args, name)
        if value is not None:
            options += [f"--{name}", str(value)]
    try:        # every value checked here, before Ray starts: not by a failing trial
        unknown = train_parser().check_known(options)
    except arguments.UsageError as error:
        raise SweepError(f"scape-train options after --: {error}") from None
    if unknown:
        raise SweepError(f"scape-train does not know {' '.join(unknown)}")
    if args.workers != 1 and train_parser().parse_known_args(["--workers", str(args.workers)])[1]:
        raise SweepError(f"--workers {args.workers}: this scape-train has no --workers option")
    return options


def _check(args: argparse.Namespace) -> None:
    from scape.sweep.trials import SweepError

    if args.workers < 1:
        raise SweepError(f"--workers must be at least 1, got {args.workers}")
    if args.eval_episodes < 1:
        raise SweepError(f"--eval-episodes must be at least 1, got {args.eval_episodes}")
    if args.cpus is not None and args.cpus < 1:
        raise SweepError(f"--cpus must be at least 1, got {args.cpus}")
    if args.address is not None and (args.netns or args.cpus is not None):
        raise SweepError("--address joins an existing cluster; --netns and --cpus apply only "
                         "to the embedded one")


_REEXECUTED = "SCAPE_SWEEP_IN_NETNS"


def _into_loopback_namespace(argv: list[str]) -> None:
    """Run this same command again inside a loopback-only network namespace (no-op once inside)."""
    import os

    from scape.sweep.netns import NamespaceError, exec_in_loopback_namespace, in_loopback_namespace

    if in_loopback_namespace():
        return
    if os.environ.get(_REEXECUTED):
        raise NamespaceError("--netns: still outside a loopback-only namespace after entering one")
    os.environ[_REEXECUTED] = "1"
    script = Path(sys.executable).parent / "scape-sweep"
    program = [str(script)] if script.is_file() else [sys.executable, "-m", "scape.cli.sweep"]
    sys.stdout.flush()
    sys.stderr.flush()
    exec_in_loopback_namespace(program + argv)


@command("scape-sweep")
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        at = argv.index("--")
        argv, extra = argv[:at], argv[at + 1:]
    args = _parser().parse_args(argv)
    stopped_by: list[int] = []           # the signal that stopped the sweep
    from scape.sweep.netns import NamespaceError
    from scape.sweep.trials import SweepError

    try:
        _check(args)
        if args.netns:   # first: before anything starts a process
            _into_loopback_namespace(argv + (["--", *extra] if extra else []))
        from scape.sweep.run import SweepOptions, run_sweep
        from scape.sweep.trials import check_trial_dirs, grid, parse_variant

        variants = [parse_variant(v) for v in args.variants] if args.variants else None
        trials = grid(args.envs, args.methods, args.seeds, variants)
        out = Path(args.out).resolve()
        states = check_trial_dirs(trials, out)     # the run directories' files, then the options
        train_options = tuple(_train_options(args, extra))
        _check_variants(trials, list(train_options))
        demos = Path(args.demos).resolve() if args.demos else out / "demos"
        configs = {t: trial_config(t, train_options) for t in trials}
        _check_demo_files(trials, states, demos, configs)
        opts = SweepOptions(out=out, demos=demos,
                            workers=args.workers, train_options=train_options,
                            eval_episodes=args.eval_episodes, address=args.address,
                            num_cpus=args.cpus, loopback_only=args.netns,
                            trial_configs=configs)
        out.mkdir(parents=True, exist_ok=True)
        from scape.sweep.run import request_stop

        def on_signal(signum: int, frame: object) -> None:
            stopped_by.append(signum)
            request_stop(signum, frame)

        for signum in (signal.SIGINT, signal.SIGTERM):   # stop the trials, keep checkpoints
            signal.signal(signum, on_signal)
        status = run_sweep(trials, opts)
        return exit_status(stopped_by[0]) if status == 130 and stopped_by else status
    except (SweepError, NamespaceError) as error:
        print(f"scape-sweep: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:      # before the trials started (demonstrations, Ray's start)
        print("scape-sweep: interrupted before the trials started", file=sys.stderr)
        return exit_status(stopped_by[0] if stopped_by else stop)
    except SystemExit as done:             # SIGTERM inside ray.init: its handler exits so
        if done.code != signal.SIGTERM:
            raise
        print("scape-sweep: interrupted before the trials started", file=sys.stderr)
        return exit_status(signal.SIGTERM)


if __name__ == "__main__":
    sys.exit(main())
