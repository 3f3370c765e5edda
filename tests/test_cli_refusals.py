"""The bad command lines of a new user's first day: each is refused in one line before any work
starts, and nothing that existed changes (docs/commands.md)."""
from __future__ import annotations

import importlib

import pytest

EXISTING = b"the user's own file\n"


def _snapshot(root) -> dict:
    return {p: p.read_bytes() if p.is_file() else None for p in root.rglob("*")}


CASES = [  # (module, argv with {tmp} for the test's folder, words the error line holds)
    ("train", ["--seed", "-1", "--out", "{tmp}/run"], "--seed"),
    ("train", ["--threads", "100000", "--out", "{tmp}/run"], "--threads"),
    ("train", ["--workers", "100000", "--out", "{tmp}/run"], "--workers"),
    ("train", ["--out", "{tmp}/file.txt"], "is a file, not a folder"),
    ("train", ["--out", "/proc/x"], "--out"),
    ("train", ["--out", "{tmp}/run", "--demos", "/proc/x/d.npz"], "--demos"),
    ("evaluate", ["--policy", "{tmp}/file.txt", "--seed", "-1"], "--seed"),
    ("evaluate", ["--policy", "{tmp}/file.txt", "--threads", "100000"], "--threads"),
    ("evaluate", ["--policy", "{tmp}/file.txt", "--json", "{tmp}/file.txt"], "--json"),
    ("evaluate", ["--policy", "{tmp}/file.txt", "--episodes", "2", "--seed", str(2 ** 32 - 1)],
     "past the last seed"),
    ("evaluate", ["--policy", "{tmp}/file.txt", "--video-episodes", "2"], "only with --video"),
    ("demos", ["--n", "1", "--out", "{tmp}/file.txt"], "exists"),
    ("demos", ["--seed", "-1", "--out", "{tmp}/d.npz"], "--seed"),
    ("demos", ["--explore-stiffness", "--out", "{tmp}/d.npz"], "--explore-stiffness needs --stiffness"),
    ("plot", ["{tmp}", "--out", "{tmp}/file.txt"], "is a file, not a folder"),
    ("deploy", ["--sim", "--policy", "scripted:hold", "--duration", "-1"], "--duration"),
    ("deploy", ["--sim", "--policy", "scripted:hold", "--log-csv", "{tmp}/run.csv"], "--sim"),
    ("deploy", ["--sim", "--policy", "scripted:hold", "--log-bus", "{tmp}/run.log"], "--sim"),
    ("deploy", ["--sim", "--policy", "scripted:hold", "--log-csv", "/proc/x/run.csv"], "--log-csv"),
    ("deploy", ["--sim", "--policy", "scripted:hold", "--can", "can1"], "--can"),
    ("deploy", ["--dry-run", "--can", "nocan7", "--policy", "scripted:hold", "--log-csv",
                "{tmp}/file.txt"], "exists"),
    ("deploy", ["--can", "nocan7", "--policy", "scripted:hold", "--log-csv", "{tmp}/file.txt"],
     "exists"),
    ("deploy", ["--can", "nocan7", "--policy", "scripted:hold", "--sensor-rate", "100"],
     "--policy-clock sensor"),
    ("emulate", ["--can", "nocan7", "--seed", "-1"], "--seed"),
    ("emulate", ["--can", "nocan7", "--duration", "-5"], "--duration"),
    ("emulate", ["--can", "nocan7", "--max-lag", "-1"], "--max-lag"),
    ("emulate", ["--can", "nocan7", "--control", "stdin", "--duration", "5"], "--duration"),
    ("emulate", ["--can", "nocan7", "--control", "stdin", "--status-every", "1"], "--status-every"),
    ("transfer", ["--policy", "scripted:hold", "--seed", "-1"], "--seed"),
    ("transfer", ["--policy", "scripted:hold", "--episodes", "50", "--json", "/proc/x/t.json"],
     "--json"),
    ("transfer", ["--policy", "scripted:hold", "--json", "{tmp}/file.txt"], "exists"),
    ("transfer", ["--policy", "scripted:hold", "--no-realtime"], "--no-realtime"),
    ("sweep", ["--envs", "nufingers", "--methods", "scape", "--seeds", "0", "--out", "{tmp}/runs",
               "--", "--cycles", "0"], "--cycles"),
    ("sweep", ["--envs", "nufingers", "--methods", "scape", "--seeds", "-1", "--out", "{tmp}/runs"],
     "--seeds"),
    ("sweep", ["--envs", "nufingers", "--methods", "scape", "--seeds", "0", "--workers", "100000",
               "--out", "{tmp}/runs"], "--workers"),
    ("report", ["{tmp}", "--out", "{tmp}/figures", "--name", "x"], "--into"),
    ("report", ["{tmp}", "--out", "{tmp}/file.txt"], "is a file, not a folder"),
    ("report", ["{tmp}", "--transfer", "--threshold", "0.5", "--out", "{tmp}/figures"],
     "--transfer"),
]


@pytest.mark.parametrize("module,argv,words", CASES,
                         ids=[f"{m}:{' '.join(a)}" for m, a, _ in CASES])
def test_refused_in_one_line_and_nothing_changes(module, argv, words, tmp_path, monkeypatch,
                                                 capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file.txt").write_bytes(EXISTING)
    before = _snapshot(tmp_path)
    main = importlib.import_module(f"scape.cli.{module}").main
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert words in lines[0], lines[0]
    assert _snapshot(tmp_path) == before


def test_demos_replace_an_existing_file_only_with_force(tmp_path, capsys):
    from scape.cli.demos import main
    from scape.demos import load_demos

    out = tmp_path / "d.npz"
    out.write_bytes(EXISTING)
    assert main(["--env", "block", "--n", "1", "--out", str(out)]) == 2
    assert out.read_bytes() == EXISTING
    assert main(["--env", "block", "--n", "1", "--out", str(out), "--force"]) == 0
    assert len(load_demos(out)) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["d.npz"]   # no temporary file left


def test_a_train_error_after_the_run_directory_was_made_removes_it(tmp_path, capsys):
    from scape.cli.train import main

    demos = tmp_path / "demos.npz"
    demos.write_bytes(b"not an npz\n")
    assert main(["--env", "block", "--epochs", "1", "--out", str(tmp_path / "runs" / "run"),
                 "--demos", str(demos), "--no-compile", "--no-progress"]) == 2
    assert "not a SCAPE demonstration file" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.npz"]
