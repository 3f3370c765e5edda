"""Ctrl-C (SIGINT) and SIGTERM: exit 130 / 143 with one line and no traceback, whenever the
signal comes; scape-train leaves a run that --resume continues, or nothing (docs/commands.md).
These start commands as processes of their own: a signal needs one."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scape.demos import load_demos
from scape.demos.schema import PAPER_DEMOS


def _default_signals() -> None:
    """In the child: SIGINT and SIGTERM at their defaults, as in a terminal. A test run started in
    the background of a shell inherits SIGINT ignored, and Python then leaves it ignored."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


def _start(prog: str, *args: str, cwd) -> subprocess.Popen:
    """The command as a user starts it from a terminal: its script beside this Python."""
    return subprocess.Popen([str(Path(sys.executable).parent / prog), *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_signals)


def _stop(proc: subprocess.Popen, signum: int, prog: str) -> str:
    """Send ``signum``; the process must exit 128 + signum with one line of its own on stderr."""
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"{prog} did not stop after {signal.Signals(signum).name}")
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err, err
    own = [line for line in err.splitlines() if line.startswith(f"{prog}:")]
    assert len(own) == 1 and err.strip().endswith(own[0]), err
    return own[0]


def _wait_for(predicate, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            pytest.fail("the command did not get there in time")
        time.sleep(0.05)


TRAIN = ["--env", "block", "--epochs", "50", "--cycles", "1", "--batches", "1",
         "--test-episodes", "1", "--no-compile", "--no-progress"]


def test_train_stopped_in_its_first_seconds_leaves_nothing_or_a_resumable_run(tmp_path):
    """The signal lands while the demonstrations are made or the first epoch runs: no checkpoint,
    so the line says there is nothing to resume and the new run directory is gone."""
    run, demos = tmp_path / "run", tmp_path / "d.npz"
    proc = _start("scape-train", *TRAIN, "--out", str(run), "--demos", str(demos), cwd=tmp_path)
    _wait_for(lambda: (run / "config.json").exists() or proc.poll() is not None)
    line = _stop(proc, signal.SIGINT, "scape-train")
    if (run / "checkpoint.pt").exists():
        assert f"scape-train --out {run} --resume" in line
    else:
        assert "nothing to resume" in line and not run.exists()
    assert not demos.exists() or len(load_demos(demos)) == PAPER_DEMOS   # never half-written


@pytest.mark.parametrize("delay,signum", [(1.0, signal.SIGTERM), (2.0, signal.SIGINT)])
def test_train_stopped_during_start_up_is_one_line(tmp_path, delay, signum):
    """While the package and torch load (the interpreter's own first tenths of a second, before
    any of scape runs, are not ours to handle)."""
    proc = _start("scape-train", *TRAIN, "--out", str(tmp_path / "run"), cwd=tmp_path)
    time.sleep(delay)
    line = _stop(proc, signum, "scape-train")
    assert "interrupted" in line and not (tmp_path / "run").exists()


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory):
    """A Block run stopped by Ctrl-C after its first checkpoint."""
    root = tmp_path_factory.mktemp("stopped")
    run = root / "run"
    proc = _start("scape-train", *TRAIN, "--out", str(run), "--demos", str(root / "d.npz"), cwd=root)
    _wait_for(lambda: (run / "checkpoint.pt").exists() or proc.poll() is not None, 300)
    line = _stop(proc, signal.SIGINT, "scape-train")
    assert f"continue with: scape-train --out {run} --resume" in line
    return run


def test_train_stopped_after_a_checkpoint_continues_with_resume(stopped_run):
    from scape.learner.trainer import load_checkpoint

    checkpoint = stopped_run / "checkpoint.pt"
    epoch, written = int(load_checkpoint(checkpoint)["epoch"]), checkpoint.stat().st_mtime_ns
    proc = _start("scape-train", "--out", str(stopped_run), "--resume", "--no-progress",
                  cwd=stopped_run.parent)
    _wait_for(lambda: checkpoint.stat().st_mtime_ns != written or proc.poll() is not None, 300)
    assert "--resume" in _stop(proc, signal.SIGTERM, "scape-train")
    assert int(load_checkpoint(stopped_run / "checkpoint.pt")["epoch"]) > epoch


@pytest.mark.parametrize("prog,args,signum", [
    ("scape-eval", ["--episodes", "100000"], signal.SIGINT),
    ("scape-transfer", ["--episodes", "100000", "--sim-episodes", "0"], signal.SIGTERM),
])
def test_a_stopped_evaluation_says_so_in_one_line(stopped_run, tmp_path, prog, args, signum):
    policy = "scripted:hold" if prog == "scape-transfer" else str(stopped_run / "policy.pt")
    proc = _start(prog, "--policy", policy, *args, cwd=tmp_path)
    time.sleep(6.0)          # in the episodes by now, or still starting: one line either way
    assert proc.poll() is None, proc.communicate()
    line = _stop(proc, signum, prog)
    assert line == f"{prog}: interrupted ({signal.Signals(signum).name})"
    assert list(tmp_path.iterdir()) == []
