"""The trials of a sweep: one run directory each, its state on disk, and how one is run.

A trial is (env, method, seed) and lives in ``OUT/<env>/<method>_s<seed>``; one of a named variant
(a set of scape-train options, ``--variants NAME:OPTIONS``) in ``OUT/<env>/<variant>/<method>_s<seed>``. Its state is read from
that directory alone, so a sweep that was interrupted (or a run trained by hand in the same layout)
is picked up where it stands:

- ``new``: no checkpoint; trained from the start.
- ``partial``: a checkpoint whose training has not finished, or a finished training without an
  evaluation; continued with ``scape-train --out RUN --resume`` (a finished one returns at once),
  then evaluated.
- ``done``: trained to the end and evaluated (``eval.json``, or the older ``eval100.txt``); skipped.

:func:`run_trial` is what a Ray task executes: ``scape-train`` and then ``scape-eval`` as child
processes of the Ray worker (the trainer stays one plain process, its output goes to
``RUN/train.log``; a crash of one trial cannot take the worker or the sweep with it; Ctrl-C or a
cancelled task stops the child with SIGINT, which leaves the last epoch's checkpoint).
"""
from __future__ import annotations

import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from scape.run_dir import EVAL_JSON, EVAL_TEXT, read_config, read_eval, read_metrics

TRAIN_LOG = "train.log"
# Options of scape-train that the sweep sets itself; refused among the pass-through options.
OWN_OPTIONS = ("--env", "--method", "--seed", "--out", "--resume", "--demos", "--workers",
               "--no-progress")


class SweepError(Exception):
    """A problem with the user's input or the cluster: one-line message."""


@dataclass(frozen=True)
class Variant:
    """A named set of scape-train options, one value of the sweep's configuration axis
    (``--variants NAME:OPTIONS``); the unnamed default variant has none."""

    name: str = ""
    options: tuple[str, ...] = ()


@dataclass(frozen=True)
class Trial:
    env: str
    method: str
    seed: int
    variant: Variant = Variant()

    @property
    def name(self) -> str:
        folder = f"{self.variant.name}/" if self.variant.name else ""
        return f"{self.env}/{folder}{self.method}_s{self.seed}"

    def run_dir(self, out: Path) -> Path:
        return out / self.name


@dataclass(frozen=True)
class TrialState:
    state: str                    # new | partial | done
    epoch: int = 0
    epochs: int | None = None     # the run's total epochs (None: not known yet)
    env_steps: int = 0
    last_overall: float | None = None
    evaluated: str = ""           # the final evaluation's overall success, as printed


@dataclass(frozen=True)
class TrialCommand:
    """What a Ray task runs for one trial: argument lists without the Python executable, which
    the worker fills in (the interpreter on its own node)."""

    run_dir: str
    train: list[str]
    evaluate: list[str]
    cwd: str
    env: dict[str, str] = field(default_factory=dict)


def demo_file(folder: Path, env: str, variant: Variant = Variant(),
              held_stiffness: float | str | None = None, n: int | None = None,
              uncertainties: bool = False) -> Path:
    """The sweep's demonstration file of ``env`` under ``variant`` (shared by its trials, made
    once): ``<env>_position.npz``, or ``<env>_<variant>.npz`` (a variant's env options change
    what is recorded), with ``_k<K>`` for demonstrations at a held stiffness K (``_found``: at the
    stiffness the search finds), ``_n<N>`` for N episodes other than the paper's number and
    ``_unc`` for episodes recorded with the env's uncertainties on."""
    from scape.demos.schema import PAPER_DEMOS, recording_suffix

    recorded = recording_suffix(held_stiffness, PAPER_DEMOS if n is None else n, uncertainties)
    return folder / f"{env}_{variant.name or 'position'}{recorded}.npz"


def parse_variant(text: str) -> Variant:
    """``NAME:OPTIONS`` (OPTIONS: scape-train options, shell-quoted) as a :class:`Variant`."""
    import re
    import shlex

    name, sep, options = text.partition(":")
    if not sep or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.+-]*", name) or name == "position":
        raise SweepError(f"--variants takes NAME:OPTIONS (NAME of letters, digits, _ . + -), got "
                         f"'{text}'")
    try:
        return Variant(name, tuple(shlex.split(options)))
    except ValueError as error:
        raise SweepError(f"--variants {name}: {error}") from None


def grid(envs: list[str], methods: list[str], seeds: list[int],
         variants: list[Variant] | None = None) -> list[Trial]:
    """Every (env, variant, method, seed), checked: known envs and methods, non-negative distinct
    seeds, distinct variant names."""
    from scape.learner.presets import METHODS
    from scape.tasks import task_names

    known = task_names()
    for env in envs:
        if env not in known:
            raise SweepError(f"unknown env '{env}'; choose from: {', '.join(known)}")
    for method in methods:
        if method not in METHODS:
            raise SweepError(f"unknown method '{method}'; choose from: {', '.join(METHODS)}")
    if any(s < 0 for s in seeds):
        raise SweepError(f"--seeds must be non-negative, got {' '.join(map(str, seeds))}")
    variants = variants or [Variant()]
    names = [v.name for v in variants]
    for option, values in (("--envs", envs), ("--methods", methods), ("--seeds", seeds),
                           ("--variants", names)):
        if len(set(values)) != len(values):
            raise SweepError(f"{option} lists a value twice: {' '.join(map(str, values))}")
    return [Trial(e, m, s, v) for e in envs for v in variants for m in methods for s in seeds]


def total_epochs(config: dict) -> int | None:
    """The epochs a run of this stored TrainConfig trains (all stages); None if not computable."""
    import gymnasium

    from scape.learner.presets import METHODS
    from scape.tasks import UnknownTaskError, get_task

    try:
        task = get_task(str(config["env"]))
        stages = len(METHODS[str(config["method"])].stages)
        if int(config.get("epochs", 0)) > 0:
            return int(config["epochs"]) * stages
        T = gymnasium.spec(task.gym_id).max_episode_steps
        steps = int(config.get("steps", 0)) or task.steps
        return max(1, steps // (int(config.get("cycles", 20)) * int(T))) * stages
    except (KeyError, ValueError, TypeError, UnknownTaskError, gymnasium.error.Error):
        return None


def trial_state(run: Path) -> TrialState:
    """The state of the run directory ``run`` (see the module docstring); RunDirError (one line)
    for a run directory whose files are damaged or foreign."""
    if not (run / "checkpoint.pt").is_file():
        return TrialState("new")
    epochs = total_epochs(read_config(run))
    rows = read_metrics(run)
    last = rows[-1] if rows else {}
    epoch = int(last.get("epoch", 0) or 0)
    env_steps = int(last.get("env_steps", 0) or 0)
    try:
        overall = float(last["eval_overall_success"]) if last else None
    except (KeyError, ValueError):
        overall = None
    result = read_eval(run)
    trained = epochs is not None and epoch >= epochs
    current = result is not None and result.env_steps in (None, env_steps)
    state = "done" if trained and current else "partial"
    return TrialState(state, epoch, epochs, env_steps, overall,
                      str(result.overall) if result is not None and current else "")


def check_trial_dirs(trials: list[Trial], out: Path) -> dict[Trial, TrialState]:
    """Every trial's run directory read as the sweep will read it, and the checkpoint a trial
    resumes from: a damaged or foreign file is a SweepError naming it, before Ray starts."""
    from scape.input_files import InputFileError, read_checkpoint

    states = {}
    for trial in trials:
        run = trial.run_dir(out)
        try:
            states[trial] = trial_state(run)
            if states[trial].state == "partial":
                read_checkpoint(run / "checkpoint.pt")
        except InputFileError as error:
            raise SweepError(f"trial {trial.name}: {error}") from None
    return states


def demo_options(config: dict) -> tuple[dict, float | str | None, int, bool]:
    """(env options, held demo stiffness: K, ``"found"`` or None, number of episodes, recorded
    with the env's uncertainties) of the demonstrations of a trial whose resolved TrainConfig
    fields are ``config``."""
    from scape.demos.schema import PAPER_DEMOS
    from scape.demos.stiffness_search import FOUND

    held = FOUND if config.get("find_demo_stiffness") else config.get("demo_stiffness") or None
    return (config.get("env_kwargs", {}), held, config.get("n_demos", PAPER_DEMOS),
            bool(config.get("demo_uncertainties", False)))


def trial_command(trial: Trial, out: Path, demos: Path, workers: int, train_options: list[str],
                  eval_episodes: int, config: dict | None = None) -> TrialCommand:
    """``scape-train`` (new or ``--resume``) and ``scape-eval`` for ``trial``, absolute paths;
    ``config``: the trial's resolved TrainConfig fields (``SweepOptions.trial_configs``)."""
    run = trial.run_dir(out).resolve()
    if (run / "checkpoint.pt").is_file():
        train = ["-m", "scape.cli.train", "--out", str(run), "--resume"]
    else:
        _, held, n, uncertain = demo_options(config or {})
        demos_path = demo_file(demos, trial.env, trial.variant, held, n, uncertain).resolve()
        train = ["-m", "scape.cli.train", "--env", trial.env, "--method", trial.method,
                 "--seed", str(trial.seed), "--out", str(run), "--demos", str(demos_path),
                 *train_options, *trial.variant.options]
        if workers != 1:   # only then: works with a scape-train that has no --workers option
            train += ["--workers", str(workers)]
    train.append("--no-progress")
    evaluate = ["-m", "scape.cli.evaluate", "--policy", str(run / "policy.pt"), "--env", trial.env,
                "--episodes", str(eval_episodes), "--json", str(run / EVAL_JSON),
                "--force"]   # a run trained further replaces its stale evaluation
    return TrialCommand(str(run), train, evaluate, cwd=str(out.resolve()),
                        env={"OMP_WAIT_POLICY": "PASSIVE"})


def _child_setup() -> None:
    """In the child before exec: SIGINT unblocked and at its default (a Ray worker blocks it, and
    the signal mask and ignored signals stay so across exec: the trainer would never see Ctrl-C),
    and SIGTERM when the worker that started it dies (Linux), so a killed sweep leaves no trainer
    writing into its run directory."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if sys.platform == "linux":
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _run(args: list[str], command: TrialCommand, stdout) -> int:
    import os

    env = {**os.environ, **command.env}
    proc = subprocess.Popen([sys.executable, *args], cwd=command.cwd, env=env, stdout=stdout,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            preexec_fn=_child_setup)
    try:
        while True:   # short waits: a cancelled Ray task's KeyboardInterrupt lands between them
            try:
                return proc.wait(timeout=0.5)
            except subprocess.TimeoutExpired:
                continue
    except BaseException:         # Ctrl-C, a cancelled Ray task: stop the child cleanly
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise


def run_trial(command: TrialCommand) -> dict:
    """Train (or resume) and then evaluate one trial; returns ``{"rc", "step", "log"}`` where
    step is the command that failed ("train" or "eval"), or "" when both succeeded."""
    run = Path(command.run_dir)
    run.mkdir(parents=True, exist_ok=True)
    log = run / TRAIN_LOG
    with open(log, "a") as f:
        f.write("== scape-sweep: python " + " ".join(command.train) + "\n")
        f.flush()
        rc = _run(command.train, command, f)
    if rc != 0:
        return {"rc": rc, "step": "train", "log": str(log)}
    with open(run / EVAL_TEXT, "w") as f:
        rc = _run(command.evaluate, command, f)
    return {"rc": rc, "step": "eval" if rc else "", "log": str(run / EVAL_TEXT if rc else log)}
