"""``scape-train``: train a SCAPE policy (or one of the paper's baselines) into a run directory.

    scape-train --env TASK [--method scape] [--seed 0] [--steps N] [--workers 1]
                [--out runs/...] [--demos demos/ENV_position.npz] [--resume] [--threads 1]
                [--matmul auto|float32|bfloat16] [--no-compile] [--regulator wilson|latest|never]
                [--algorithm ddpg|td3] [--env-kwargs KEY=VALUE ...] [--demo-stiffness found|paper|K]
                [--no-stiffness-cloning] [--self-imitation replay|successful] [--n-demos 25]

The run directory gets config.json, metrics.csv, TensorBoard events, checkpoint.pt (every epoch)
and policy.pt (TorchScript). ``--resume`` continues a stopped run from its last checkpoint with the
configuration stored in the run directory.
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import asdict
from pathlib import Path

from scape.cli import arguments
from scape.cli.signals import command, exit_status


# Options that configure a run, with their TrainConfig field; --resume refuses them when they
# differ from the stored run.
_RUN_OPTIONS = {"env": "env", "method": "method", "seed": "seed", "steps": "steps",
                "epochs": "epochs", "cycles": "cycles", "batches": "batches",
                "test_episodes": "test_episodes", "demos": "demos", "threads": "threads",
                "device": "device", "matmul": "matmul_dtype", "workers": "workers",
                "regulator": "regulator", "regulator_episodes": "regulator_episodes",
                "algorithm": "algorithm", "env_kwargs": "env_kwargs",
                "demo_stiffness": "demo_stiffness", "clone_stiffness": "clone_stiffness",
                "self_imitation": "self_imitation", "pretrain_steps": "pretrain_steps",
                "q_filter_critic": "filter_critic", "q_filter_margin": "filter_margin",
                "batch_size": "batch_size", "n_demos": "n_demos", "save_every": "save_every",
                "policy_average": "policy_average", "demo_rungs": "demo_rungs",
                "q_filter_scope": "filter_scope", "stiffness_noise": "stiffness_noise",
                "q_term": "q_term", "random_scope": "random_scope", "replay_k": "replay_k",
                "random_eps": "random_eps", "demo_uncertainties": "demo_uncertainties"}


# --demo-stiffness's words beside a number, as TrainConfig fields
_DEMO_STIFFNESS_WORDS = {"found": {"find_demo_stiffness": True, "demo_stiffness": 0.0},
                         "paper": {"find_demo_stiffness": False, "demo_stiffness": 0.0}}


def demo_file(text: str) -> str:
    """--demos: a demonstration file to read, or where to make one (when absent)."""
    path = Path(text)
    return str(arguments.input_file(text) if path.exists() else
               arguments.output_file_in_new_folder(text))


demo_file.bad = ["", ".", "/proc/x/d.npz", "/dev/null/d.npz"]   # type: ignore[attr-defined]


def _parser() -> argparse.ArgumentParser:
    from scape.learner.configuration import TOOLKIT_DEFAULTS as t
    from scape.learner.ddpg_bc import (ALGORITHMS, FILTER_CRITICS, FILTER_MARGINS, FILTER_SCOPES,
                                       Q_TERMS)
    from scape.learner.presets import METHODS
    from scape.learner.regulator import RULES
    from scape.learner.trainer import RANDOM_SCOPES, SELF_IMITATION, TrainConfig
    from scape.tasks import TASKS, task_names

    d = TrainConfig()
    names = task_names()
    p = arguments.Parser(prog="scape-train", description="Train SCAPE (DDPG + HER + BC).")
    # Run options default to None so that --resume can tell what the user gave; the defaults
    # shown are TrainConfig's.
    p.add_argument("--env", default=None,
                   help="task (default %s): " % d.env + "; ".join(
                       f"{n} ({TASKS[n].description})" for n in names))
    p.add_argument("--method", default=None, help=f"preset (default {d.method}): " + ", ".join(METHODS))
    p.add_argument("--seed", type=arguments.seed, default=None, help=f"seed (default {d.seed})")
    p.add_argument("--steps", type=arguments.count(0), default=None,
                   help="exploration env steps per stage (default: the task's, the authors' budget: "
                        + ", ".join(f"{n} {TASKS[n].steps:g}" for n in names)
                        + "; epochs = steps // (cycles*T))")
    p.add_argument("--epochs", type=arguments.count(0), default=None, help="number of epochs (overrides --steps)")
    p.add_argument("--cycles", type=arguments.count(1), default=None, help=f"cycles per epoch (default {d.cycles})")
    p.add_argument("--batches", type=arguments.count(0), default=None,
                   help=f"gradient steps per cycle (default {d.batches})")
    p.add_argument("--test-episodes", type=arguments.count(1), default=None,
                   help=f"evaluation episodes per epoch (default {d.test_episodes})")
    p.add_argument("--workers", type=arguments.workers, default=None,
                   help=f"exploration workers (default {d.workers}; the authors' setup: 8): per "
                        "cycle one episode each, per gradient step N x the batch, per epoch N x "
                        "the test episodes; envs step in parallel; --steps stays per worker")
    p.add_argument("--env-kwargs", nargs="+", type=arguments.key_value, default=None, metavar="KEY=VALUE",
                   help="env options (the env constructor's keyword arguments, e.g. "
                        "goal_includes_force=true force_estimate=commanded for block; "
                        "docs/tasks.md); stored in config.json and the policy")
    p.add_argument("--regulator", default=None, choices=list(RULES),
                   help=f"imitation regulator rule (default {t['regulator']}; --paper: "
                        f"{d.regulator}; wilson: the lower Wilson 95 %% "
                        "bound of the latest evaluations' overall success, pooled over at least "
                        "--regulator-episodes, reaches SR_ref; latest: the authors' latest-"
                        "evaluation rule; never: clone the demonstrations throughout)")
    p.add_argument("--self-imitation", default=None, choices=list(SELF_IMITATION),
                   help=f"cloning source after the regulator's switch (default {d.self_imitation}: "
                        "the whole replay, the paper's; successful: only episodes that ended in "
                        "overall success)")
    p.add_argument("--demo-stiffness", type=arguments.held_stiffness(*_DEMO_STIFFNESS_WORDS),
                   default=None, metavar="found|paper|K",
                   help="the stiffness of the demonstrations the run makes (default found: the "
                        "scripted demonstrator at the stiffest of 1, 0.45, 0.2, 0.089, 0.04 k_max "
                        "(the ladder down to the k_lim floor) at which every one of its episodes "
                        "is safe; paper: the paper's augmentation of position-control "
                        "demonstrations, k = k_max, as --paper; K: the script held at k = K k_max, "
                        "0 < K <= 1); a --demos file must have been recorded so (scape-demos "
                        "--stiffness found|K; docs/learner.md)")
    p.add_argument("--demo-uncertainties", action=argparse.BooleanOptionalAction, default=None,
                   help="the demonstrations the run makes are recorded with the env's "
                        "uncertainties on (observation noise, kicks, control failures), as the "
                        "policy trains and is evaluated (default %s; a --demos file must have "
                        "been recorded so: scape-demos --uncertainties)"
                        % ("on" if t.get("demo_uncertainties") else "off, the paper's"))
    p.add_argument("--no-stiffness-cloning", dest="clone_stiffness", action="store_const",
                   const=False, default=None,
                   help="the cloning term leaves out the stiffness entries (a_k, a_klim) of the "
                        "demonstrations' actions (default: clone all entries, the paper's)")
    p.add_argument("--pretrain-steps", type=arguments.count(0), default=None, metavar="N",
                   help="N gradient steps on the demonstrations alone before the first "
                        "exploration episode: the critic learns their returns, the actor clones "
                        "them without the Q-filter (default 0: none, the paper's)")
    p.add_argument("--q-filter-critic", default=None, choices=list(FILTER_CRITICS),
                   help="the critic the Q-filter asks, Q(s, a_demo) > Q(s, pi(s)) (default first, "
                        "the one the actor climbs; second: td3's twin, which the actor does not "
                        "climb; docs/learner.md)")
    p.add_argument("--q-filter-margin", default=None, choices=list(FILTER_MARGINS),
                   help=f"the Q-filter's tolerance (default {t['filter_margin']}; --paper: "
                        f"{d.filter_margin}, the paper's: clone where "
                        "Q(s, a_demo) > Q(s, pi(s)); td-error: where Q(s, a_demo) > Q(s, pi(s)) - "
                        "sqrt(the critic's mean squared TD error on the batch); td-error-pose: "
                        "that margin for the pose part's decision only, with --q-filter-scope "
                        "parts; docs/learner.md)")
    p.add_argument("--demo-rungs", type=arguments.count(1), default=None, metavar="N",
                   help=f"N > 1: each position-control demonstration replayed in stiffness control "
                        f"at N held stiffnesses, geometric from k_max down to the k_lim floor, "
                        f"instead of --demo-stiffness (default {d.demo_rungs}: none; "
                        "docs/learner.md)")
    p.add_argument("--q-filter-scope", default=None, choices=list(FILTER_SCOPES),
                   help=f"what one Q-filter decision covers (default {d.filter_scope}: the whole "
                        "action, the paper's; parts: the pose part and the stiffness part of a "
                        "demonstration's action apart)")
    p.add_argument("--batch-size", type=arguments.count(2), default=None, metavar="N",
                   help=f"rows per gradient step and worker, half of them cloning rows where the "
                        f"method clones (default {d.batch_size}, the paper's; the authors' 8 "
                        "workers average 8 such batches: --workers 8 or, at one worker's data, "
                        "--batch-size 2048)")
    p.add_argument("--regulator-episodes", type=arguments.count(1), default=None,
                   help=f"test episodes the wilson rule pools at least (default {d.regulator_episodes})")
    p.add_argument("--algorithm", default=None, choices=list(ALGORITHMS),
                   help=f"actor-critic under the cloning term, Q-filter and regulator (default "
                        f"{t['algorithm']}; --paper: {d.algorithm}, the paper's DDPG; td3: twin "
                        "critics, target-policy noise, delayed actor steps; docs/learner.md)")
    p.add_argument("--paper", action="store_true",
                   help="the paper's method as written: DDPG, the imitation regulator, the "
                        "paper's augmentation (k = k_max) of its 25 demonstrations, the Q-filter "
                        "without a margin, the last actor exported (default: the toolkit's "
                        "method, docs/learner.md)")
    p.add_argument("--out", type=arguments.output_dir, default=None, help="run directory (default runs/ENV_METHOD_sSEED)")
    p.add_argument("--demos", type=demo_file, default=None, help="demonstration file (made there when absent; "
                   "default demos/ENV_position.npz)")
    p.add_argument("--n-demos", type=arguments.count(1), default=None, metavar="N",
                   help=f"demonstration episodes the run clones (default {t['n_demos']}; --paper: "
                        f"{d.n_demos}, the paper's; on the ladder each is replayed at every rung); "
                        "the first N of a --demos file, which must hold at least N (scape-demos "
                        "--n N)")
    p.add_argument("--policy-average", type=arguments.number(0.0, 1.0), default=None, metavar="F",
                   help="policy.pt averages the actor's weights over the last fraction F of each "
                        f"stage's epochs (default {d.policy_average:g}: the last actor, the "
                        "paper's; docs/learner.md)")
    p.add_argument("--q-term", default=None, choices=list(Q_TERMS),
                   help="weight of the actor's Q term: fixed, the paper's 0.001 (default), or "
                        "normalized: divided by max(1, mean |Q(s, pi(s))|) of the batch, as "
                        "TD3+BC balances it against the cloning term (docs/learner.md)")
    p.add_argument("--random-scope", default=None, choices=list(RANDOM_SCOPES),
                   help="what the exploration's random actions (10 %% of the steps) draw: the "
                        "whole action (default, the paper's) or the stiffness entries [a_k, "
                        "a_klim] only, the pose keeping the policy's noisy action")
    p.add_argument("--random-eps", type=arguments.number(0.0, 1.0), default=None, metavar="E",
                   help="share of the exploration's steps that take a random action (default: "
                        "the paper's, 0.1 where the stage clones demonstrations, else 0.3; 0: "
                        "none, the Gaussian noise only)")
    p.add_argument("--stiffness-noise", type=arguments.number(0.0, 1.0), default=None, metavar="S",
                   help="std of the exploration noise on the stiffness entries [a_k, a_klim] "
                        "(default 0: the method's noise on every entry, the paper's 0.1)")
    p.add_argument("--replay-k", type=arguments.count(0), default=None, metavar="K",
                   help=f"HER: relabelled goals per real goal, a sampled transition's goal "
                        f"replaced by a later achieved goal of its episode with p = 1 - 1/(1 + K) "
                        f"(default {d.replay_k}, the paper's: p = 0.8; 0: no relabelling)")
    p.add_argument("--save-every", type=arguments.count(0), default=None, metavar="N",
                   help="also keep the actor of every N-th epoch as policy_epochE.pt (default 0: "
                        "none)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--device", default=None, help="torch device (cpu)")
    p.add_argument("--threads", type=arguments.threads, default=None,
                   help=f"torch threads (default {d.threads}: the networks are small, see docs/learner.md)")
    p.add_argument("--matmul", default=None, choices=["auto", "float32", "bfloat16"],
                   help="precision of the layers' matrix products in the gradient step (default "
                        "auto: bfloat16 on CPUs with AMX, else float32; docs/learner.md)")
    p.add_argument("--no-compile", action="store_true",
                   help="run the gradient step uncompiled (default: torch.compile it, about 20 s "
                        "at the start, then 1.2-1.6x faster steps; falls back by itself where it "
                        "fails)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _given(args: argparse.Namespace) -> dict:
    """The run options the user gave, as TrainConfig fields."""
    given = {field: getattr(args, option) for option, field in _RUN_OPTIONS.items()
             if getattr(args, option) is not None}
    held = given.pop("demo_stiffness", None)
    if held is not None:
        given.update(_DEMO_STIFFNESS_WORDS.get(held) or {"find_demo_stiffness": False,
                                                           "demo_stiffness": held})
    return given


def _option_of(field: str) -> str:
    """The scape-train option that sets a TrainConfig field."""
    if field == "find_demo_stiffness":
        return "demo-stiffness"
    return next(o for o, f in _RUN_OPTIONS.items() if f == field).replace("_", "-")


def _resumed_config(out: Path, args: argparse.Namespace):
    """The stored run's configuration, its config.json and checkpoint read (and refused when
    damaged) before any work; the options given must agree with it."""
    from scape.input_files import read_checkpoint
    from scape.learner.trainer import TrainConfig, TrainError
    from scape.run_dir import CONFIG_JSON, read_config

    if not (out / CONFIG_JSON).is_file():
        raise TrainError(f"{out} holds no run to resume (no config.json)")
    try:
        cfg = TrainConfig.from_dict(read_config(out))
    except TypeError:
        raise TrainError(f"{out / CONFIG_JSON} is damaged (its 'train' configuration has fields "
                         "of the wrong kind); start a new run") from None
    if (out / "checkpoint.pt").exists():
        read_checkpoint(out / "checkpoint.pt")
    stored = asdict(cfg)
    for field, value in _given(args).items():
        if field == "matmul_dtype" and value == "auto":
            continue
        if stored[field] != value:
            option = _option_of(field)
            raise TrainError(f"--{option} {value} differs from the run in {out} ({stored[field]}); "
                             "--resume continues a run with its stored configuration")
    return cfg


def _check_demo_file(cfg) -> None:
    """A new run's demonstration file (--demos or the default one), when it exists and the
    method clones demonstrations: read and checked (``scape.input_files.read_demos``) before the
    run directory, the envs or the networks are made."""
    from scape.input_files import read_demos
    from scape.learner.presets import METHODS
    from scape.learner.trainer import demo_path
    from scape.tasks import UnknownTaskError, get_task

    path = demo_path(cfg)             # --demos, or the default file a run of this cfg clones
    if not path.exists() or cfg.method not in METHODS:
        return
    if not any(stage.uses_demos for stage in METHODS[cfg.method].stages):
        return
    try:
        task = get_task(cfg.env)
    except UnknownTaskError:
        return                        # the Trainer names the known tasks
    read_demos(path, task, cfg.env_kwargs, cfg.demo_recording, cfg.n_demos, cfg.demo_uncertainties)


def _parse_env_kwargs(args: argparse.Namespace, env: str) -> str:
    """Replace ``args.env_kwargs`` (KEY=VALUE items) by the env's typed options; the error line,
    or ''. With --resume the env is the stored run's."""
    from scape.tasks import UnknownTaskError, get_task
    from scape.tasks.env_options import EnvOptionError, parse_env_kwargs

    if args.resume and args.env is None and args.out:
        from scape.run_dir import RunDirError, read_config

        try:
            env = str(read_config(Path(args.out))["env"])
        except RunDirError:
            pass   # _resumed_config says what is wrong with the run
    try:
        args.env_kwargs = parse_env_kwargs(get_task(env), args.env_kwargs)
    except (EnvOptionError, UnknownTaskError) as error:
        return str(error)
    return ""


def passive_openmp() -> None:
    """Let idle OpenMP threads sleep instead of spinning (before torch loads).

    Matters only with --threads > 1: spinning workers on a 2-core machine that is also busy elsewhere
    (the env, another seed, a compiler) run about ten times slower than one thread; passive waiting
    keeps them at least as fast as one thread. A value the user set wins.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


# What a run directory holds before its first checkpoint, all written by the trainer.
_FIRST_EPOCH_FILES = ("config.json", "metrics.csv", "policy.pt", "policy.pt.tmp", "checkpoint.pt.tmp",
                      "events.out.tfevents.*")


def _discard_unstarted_run(out: Path, ancestor: Path) -> bool:
    """Remove a run directory this command made that holds no checkpoint yet (its files are the
    trainer's), and the empty folders made above it up to ``ancestor``; True when removed."""
    if not out.is_dir() or (out / "checkpoint.pt").exists():
        return False
    for pattern in _FIRST_EPOCH_FILES:
        for path in out.glob(pattern):
            if path.is_file():
                path.unlink()
    folder = out.resolve()
    try:
        while folder != ancestor and folder != folder.parent:
            folder.rmdir()            # only when empty: a file the trainer did not write stays
            folder = folder.parent
    except OSError:
        pass
    return not out.exists()


@command("scape-train")
def main(argv: list[str] | None = None) -> int:
    passive_openmp()
    from scape.input_files import InputFileError
    from scape.learner.configuration import resolve_train_config
    from scape.learner.trainer import TrainConfig, Trainer, TrainError

    args = _parser().parse_args(argv)
    d = TrainConfig()
    if args.env_kwargs is not None:
        error = _parse_env_kwargs(args, args.env or d.env)
        if error:
            return arguments.fail("scape-train", error)
    given = _given(args)
    out = Path(args.out or f"runs/{given.get('env', d.env)}_{given.get('method', d.method)}"
               f"_s{given.get('seed', d.seed)}")
    ancestor = arguments.nearest_existing(out).resolve()   # a new run dir is removed on failure
    new_run = not out.exists()
    if args.out is None:
        try:
            arguments.output_dir(str(out))
        except argparse.ArgumentTypeError as error:
            return arguments.fail("scape-train", f"run directory {out}: {error}")
    try:
        if args.resume:
            cfg = _resumed_config(out, args)
            cfg.compile = cfg.compile and not args.no_compile   # a speed option: it applies
        else:
            cfg = TrainConfig(**resolve_train_config(given, args.paper),
                              compile=not args.no_compile)
            cfg.check()
            _check_demo_file(cfg)
        trainer = Trainer(out, cfg, progress=not args.no_progress, resume=args.resume)
        row = trainer.train()
    except (TrainError, InputFileError) as error:
        if new_run:
            _discard_unstarted_run(out, ancestor)
        return arguments.fail("scape-train", error)
    except KeyboardInterrupt as stop:
        if (out / "checkpoint.pt").is_file():
            print(f"scape-train: interrupted; continue with: scape-train --out {out} --resume",
                  file=sys.stderr)
        else:
            removed = new_run and _discard_unstarted_run(out, ancestor)
            print("scape-train: interrupted before the first epoch ended: nothing to resume"
                  + (f" ({out} removed)" if removed else ""), file=sys.stderr)
        return exit_status(stop)
    if row:
        print(f"done: {row['epoch']} epochs, {row['env_steps']} env steps, "
              f"{row['wall_time_s']:.0f} s; eval task {row['eval_task_success']:.2f}, "
              f"safety {row['eval_safety_success']:.2f}, overall {row['eval_overall_success']:.2f}; "
              f"policy: {out / 'policy.pt'}")
    else:
        print(f"nothing to do: the run in {out} is complete; policy: {out / 'policy.pt'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
