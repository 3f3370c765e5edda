"""scape-train refuses bad input with one line naming the option, and leaves existing runs alone."""
from __future__ import annotations

import json

import numpy as np
import pytest

from scape.cli.train import main


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("scape-train: error: ")
    return err


@pytest.mark.parametrize("option,value", [("--epochs", "-3"), ("--batches", "-1"),
                                          ("--steps", "-5"), ("--cycles", "0"),
                                          ("--test-episodes", "0"), ("--threads", "0")])
def test_negative_numbers_are_refused_naming_the_option(tmp_path, capsys, option, value):
    err = _error(capsys, ["--out", str(tmp_path / "run"), option, value])
    assert option in err
    assert not (tmp_path / "run").exists()


def test_unknown_env_lists_the_known_ones(tmp_path, capsys):
    err = _error(capsys, ["--env", "bogus", "--out", str(tmp_path / "run")])
    assert "unknown env 'bogus'" in err and "block" in err and "nufingers" in err


def test_resume_refuses_options_that_differ_from_the_run(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    stored = {"train": {"env": "nufingers", "method": "scape", "seed": 0}}
    (run / "config.json").write_text(json.dumps(stored))
    err = _error(capsys, ["--resume", "--out", str(run), "--env", "bogus"])
    assert "--env bogus differs from the run" in err
    assert json.loads((run / "config.json").read_text()) == stored


def test_garbage_demo_file_is_named_as_such(tmp_path, capsys):
    demos = tmp_path / "demos.npz"
    demos.write_bytes(b"not an npz at all\n" * 10)
    err = _error(capsys, ["--env", "block", "--epochs", "1", "--out", str(tmp_path / "run"),
                          "--demos", str(demos), "--no-compile", "--no-progress"])
    assert "not a SCAPE demonstration file" in err and "allow_pickle" not in err


def test_demo_file_of_another_task_is_refused(tmp_path, capsys):
    from scape.demos import save_demos
    from scape.tasks.block.demos import record_demos

    demos = save_demos(tmp_path / "block.npz", record_demos(n=1, seed=0))
    err = _error(capsys, ["--env", "nufingers", "--epochs", "1", "--out", str(tmp_path / "run"),
                          "--demos", str(demos), "--no-compile", "--no-progress"])
    assert "obs/action dims" in err
    assert np.load(demos)["obs"].shape[0] == 1   # the file is left alone
