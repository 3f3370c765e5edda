"""Running a sweep: skip what is done, make missing demonstrations, run the rest on Ray."""
from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scape.sweep.progress import ProgressBoard
from scape.sweep.trials import (TRAIN_LOG, SweepError, Trial, demo_file, demo_options,
                                trial_command, trial_state)


@dataclass(frozen=True)
class SweepOptions:
    out: Path                      # absolute, as every path of a sweep (the driver changes folder)
    demos: Path                    # folder of the demonstration files (<env>_position.npz)
    workers: int = 1
    train_options: tuple[str, ...] = ()
    eval_episodes: int = 100
    address: str | None = None     # None: an embedded local cluster
    num_cpus: int | None = None    # CPUs of the embedded cluster (None: all of this machine)
    loopback_only: bool = False    # refuse to run if Ray listens on a non-loopback address
    poll_s: float = 2.0
    # each trial's TrainConfig fields as its new scape-train resolves them (the CLI's parse of
    # the options and the library's defaults): what decides its demonstrations
    trial_configs: Mapping[Trial, dict[str, Any]] = field(default_factory=dict)


def _make_demos(trials: list[Trial], folder: Path,
                configs: Mapping[Trial, dict[str, Any]]) -> None:
    """The demonstration file of each trial that needs one, recorded with the trial's env options
    and demo stiffness, as its scape-train would make it; trials that agree share one file."""
    from scape.learner.demo_data import DemoError, make_demo_file
    from scape.tasks import get_task

    for trial in trials:
        env_kwargs, held, n, uncertain = demo_options(configs.get(trial, {}))
        path = demo_file(folder, trial.env, trial.variant, held, n, uncertain)
        if not path.exists():
            print(f"making {n} demonstrations of {trial.env} into {path}", flush=True)
            folder.mkdir(parents=True, exist_ok=True)
            try:
                make_demo_file(get_task(trial.env), n, path, env_kwargs, held,
                               uncertainties=uncertain)
            except DemoError as error:
                raise SweepError(str(error)) from None


def _activity(trial: Trial, out: Path, started: float, current: str) -> str:
    """queued until the trial's task has written its log in this sweep."""
    log = trial.run_dir(out) / TRAIN_LOG
    if current == "queued" and log.is_file() and log.stat().st_mtime >= started:
        return "training"
    return current


_stop_requested = threading.Event()


def request_stop(signum: int, frame: object) -> None:
    """The sweep's SIGINT and SIGTERM handler: Ctrl-C. The flag outlives the KeyboardInterrupt,
    which a signal arriving inside one of Ray's calls may not carry out of it; the wait loop
    checks the flag after every poll."""
    _stop_requested.set()
    raise KeyboardInterrupt


def run_sweep(trials: list[Trial], opts: SweepOptions) -> int:
    """0 when every trial is done, 1 when one failed, 130 when interrupted."""
    from scape.learner.presets import METHODS
    from scape.sweep import cluster
    from scape.sweep.netns import non_loopback_listeners

    out = opts.out
    states = {t: trial_state(t.run_dir(out)) for t in trials}
    todo = [t for t in trials if states[t].state != "done"]
    activity = {t: "queued" if t in todo else "skipped" for t in trials}
    board = ProgressBoard(out, trials)
    print(f"sweep: {len(trials)} trials in {out}: {len(todo)} to run "
          f"({sum(states[t].state == 'partial' for t in todo)} resumed), "
          f"{len(trials) - len(todo)} done already", flush=True)
    if not todo:
        board.update(activity)
        return 0
    started = time.time()
    # Ray's workers start in the driver's working directory and import from it first: from a
    # source checkout they would import its uncompiled `scape/`. The output folder is neutral.
    here = os.getcwd()
    os.chdir(out)
    try:
        info = cluster.connect(opts.address, opts.num_cpus)
    except BaseException:
        os.chdir(here)
        raise
    try:
        cpus = max(1, min(opts.workers, info.largest_node_cpus or 1))
        print(f"ray: {'embedded local cluster' if info.address == 'local' else info.address}, "
              f"node ip {', '.join(info.node_ips)}, {info.cpus} CPUs; {cpus} CPU(s) per trial",
              flush=True)
        if opts.loopback_only:
            exposed = non_loopback_listeners()
            if exposed:
                raise SweepError(f"Ray listens on non-loopback addresses {', '.join(exposed)}")
            print("ray: every listening socket is on loopback", flush=True)
        _make_demos([t for t in todo if states[t].state == "new"
                     and any(s.uses_demos for s in METHODS[t.method].stages)], opts.demos,
                    opts.trial_configs)
        refs = {cluster.submit(trial_command(t, out, opts.demos, opts.workers,
                                             list(opts.train_options), opts.eval_episodes,
                                             opts.trial_configs.get(t, {})),
                               cpus): t for t in todo}
        return _wait(refs, activity, board, out, started, opts.poll_s)
    finally:
        cluster.shutdown()
        os.chdir(here)


def _wait(refs: dict, activity: dict, board: ProgressBoard, out: Path, started: float,
          poll_s: float) -> int:
    import ray

    pending = list(refs)
    failed = False
    try:
        while pending:
            for t in activity:
                activity[t] = _activity(t, out, started, activity[t])
            board.update(activity)
            ready, pending = ray.wait(pending, num_returns=1, timeout=poll_s)
            if _stop_requested.is_set():
                raise KeyboardInterrupt
            for ref in ready:
                trial = refs[ref]
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as error:   # the task itself failed
                    first = next((li for li in str(error).splitlines() if li.strip()), "")
                    result = {"rc": -1, "step": f"{type(error).__name__} ({first[:200]})",
                              "log": ""}
                if result["rc"] == 0:
                    activity[trial] = "done"
                else:
                    failed = True
                    activity[trial] = f"failed: {result['step']} exit {result['rc']}" + (
                        f", see {result['log']}" if result["log"] else "")
        board.update(activity)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref)
        ray.wait(pending, num_returns=len(pending), timeout=90)
        for ref in pending:
            activity[refs[ref]] = "interrupted"
        board.update(activity)
        print("sweep interrupted; run the same command again to resume it", file=sys.stderr)
        return 130
    if failed:
        print("sweep: some trials failed (their lines name the log)", file=sys.stderr)
    return 1 if failed else 0
