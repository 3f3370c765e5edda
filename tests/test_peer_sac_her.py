"""bench/peers/sac_her.py: SB3's SAC + HER trained and scored as a run directory that scape-report
reads beside the learner's runs; resume continues it and refuses a different budget."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from scape.report.tables import summarize, table
from scape.run_dir import read_eval, read_metrics

pytest.importorskip("stable_baselines3")
SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "peers" / "sac_her.py"


def _peer(out: Path, steps: int, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--env", "nufingers", "--out", str(out),
                           "--steps", str(steps), "--cycles", "1", "--eval-episodes", "3", *extra],
                          capture_output=True, text=True, timeout=300)


def test_peer_run_is_a_run_directory_that_resumes(tmp_path):
    run = tmp_path / "sb3-sac-her_s0"
    first = _peer(run, 150)
    assert first.returncode == 0, first.stderr
    rows = read_metrics(run)
    assert [int(r["env_steps"]) for r in rows] == [75, 150]      # one epoch per 1 x T steps
    result = read_eval(run)
    assert result is not None and result.episodes == 3 and result.env_steps == 150
    assert 0.0 <= result.overall.rate <= result.task.rate <= 1.0

    again = _peer(run, 150)
    assert again.returncode != 0 and "--resume" in again.stderr  # an existing run is not overwritten
    other_budget = _peer(run, 300, "--resume")
    assert other_budget.returncode != 0 and "same --env, --steps" in other_budget.stderr
    assert len(read_metrics(run)) == 2
    finished = _peer(run, 150, "--resume")     # a finished run: evaluated again, rows kept
    assert finished.returncode == 0, finished.stderr
    assert [int(r["epoch"]) for r in read_metrics(run)] == [1, 2]

    text = table([summarize(run)])
    assert "| sb3-sac-her | - | 0 | 150 |" in text
