"""Every file a scape-* command reads because the user named it is refused, when it is not what it
should be, in one line naming the file, exit status 2, with nothing written (docs/commands.md,
*Files*): the way tests/test_cli_arguments.py walks every option, this walks every reader of
``scape.input_files`` and ``scape.run_dir`` with a foreign, an empty, a truncated and, where the
file has one, an other-version and an other-task file, through every command that reads it.

The good files come from one tiny real toy run (config.json, metrics.csv, checkpoint.pt,
policy.pt, its demonstrations, eval.json from scape-eval --json), a transfer.json as
scape-transfer writes it, the shipped motor map and a results page with scape-report markers.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from learner_toy_env import register_toy
from scape.cli import arguments
from scape.paths import hardware_dir

register_toy()

RUN = "runs/toy/scape_s0"     # the toy run inside each test's folder (a sweep's layout)


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    """A folder with one good file of every kind (see the module docstring)."""
    from scape.cli import evaluate
    from scape.learner.trainer import TrainConfig, Trainer

    root = tmp_path_factory.mktemp("good")
    run = root / RUN
    cfg = TrainConfig(env="toy", method="scape", seed=0, epochs=1, cycles=1, batches=1,
                      test_episodes=1, hidden=8, threads=1, demos=str(root / "demos.npz"))
    Trainer(run, cfg, progress=False).train()
    with contextlib.redirect_stdout(io.StringIO()):
        assert evaluate.main(["--policy", str(run / "policy.pt"), "--env", "toy",
                              "--episodes", "2", "--json", str(run / "eval.json")]) == 0
    (run / "eval100.txt").write_text(
        "policy p: method scape, control stiffness, env tests/PointPush-v0; 2 episodes\n"
        "  task     success  1.000   95% CI [0.342, 1.000]\n"
        "  safety   success  1.000   95% CI [0.342, 1.000]\n"
        "  overall  success  1.000   95% CI [0.342, 1.000]\n")
    rate = [1.0, [0.5, 1.0]]
    robot = {"episodes": 2, "overall_success": rate, "task_success": rate, "safe": rate,
             "force_peak_mean": 1.0, "force_peak_max": 2.0, "faults": 0}
    (run / "transfer.json").write_text(json.dumps({"args": {}, "summary": {"robot": robot,
                                                                           "sim": robot}}))
    shutil.copy(hardware_dir("nufingers") / "motors.yaml", root / "motors.yaml")
    (root / "page.md").write_text("# Results\n\n<!-- scape-report: toy -->\nold table\n"
                                  "<!-- /scape-report: toy -->\n\nThe end of the page.\n")
    return root


# -- bad versions of a good file -----------------------------------------------------------------

def _json_with(**changes) -> Callable[[bytes], bytes]:
    def change(data: bytes) -> bytes:
        d = json.loads(data)
        d.update(changes)
        return json.dumps(d).encode()
    return change


def _policy_with(**changes) -> Callable[[bytes], bytes]:
    """The policy with its metadata changed, saved again as TorchScript."""
    def change(data: bytes) -> bytes:
        import torch

        module = torch.jit.load(io.BytesIO(data))
        meta = {**json.loads(module.metadata_json), **changes}
        module.metadata_json = json.dumps(meta)
        out = io.BytesIO()
        torch.jit.save(module, out)
        return out.getvalue()
    return change


def _demos_with(**changes) -> Callable[[bytes], bytes]:
    def change(data: bytes) -> bytes:
        with np.load(io.BytesIO(data)) as npz:
            arrays = {k: npz[k] for k in npz.files}
        arrays["metadata"] = np.array(json.dumps({**json.loads(str(arrays["metadata"])),
                                                  **changes}))
        out = io.BytesIO()
        np.savez(out, **arrays)
        return out.getvalue()
    return change


def _checkpoint_of_version(data: bytes) -> bytes:
    import torch

    state = torch.load(io.BytesIO(data), weights_only=True)
    state["format"] = "scape-learner-checkpoint-0"
    out = io.BytesIO()
    torch.save(state, out)
    return out.getvalue()


def _half(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _header_cut(data: bytes) -> bytes:
    """A metrics.csv cut inside its header line (a cut in a row's line is the log's last line
    being written, which readers leave out)."""
    return data[: data.index(b"\n") // 2]


FOREIGN = {  # a file of another program, of the same kind
    "json": b'{"name": "another program", "items": [1, 2, 3]}\n',
    "csv": b"date,temperature\n2024-01-01,3.5\n2024-01-02,4.0\n",
    "binary": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4,
    "yaml": b"colours: [red, green, blue]\nsize: 3\n",
    "text": b"Shopping list\n- bread\n- milk\n",
}

# The files (path in the good folder, kind of content), with their bad versions beyond the
# foreign, empty and truncated ones.
FILES = {
    "config.json": (f"{RUN}/config.json", "json", {}),
    "metrics.csv": (f"{RUN}/metrics.csv", "csv", {"truncated": _header_cut}),
    "eval.json": (f"{RUN}/eval.json", "json", {"other-version": _json_with(format="scape-eval-0")}),
    "eval100.txt": (f"{RUN}/eval100.txt", "text", {}),
    "transfer.json": (f"{RUN}/transfer.json", "json", {}),
    "checkpoint.pt": (f"{RUN}/checkpoint.pt", "binary", {"other-version": _checkpoint_of_version}),
    "policy.pt": (f"{RUN}/policy.pt", "binary", {"other-version": _policy_with(env_version="v9"),
                                                  "other-task": _policy_with(env="nufingers")}),
    "robot policy.pt": (f"{RUN}/policy.pt", "binary", {
        "other-version": _policy_with(env="nufingers", env_id="scape/NuFingers-v0",
                                      env_version="v9"),
        "other-task": lambda data: data}),       # the toy policy is not the robot's
    "demos.npz": ("demos.npz", "binary", {"other-version": _demos_with(format_version=0),
                                          "other-task": _demos_with(env_id="scape/Block-v0")}),
    "motors.yaml": ("motors.yaml", "yaml", {}),
    "page.md": ("page.md", "text", {}),
}

# (command, file, its argv: {run} the run directory, {file} the file, {tmp} the test's folder)
COMMANDS = [
    ("scape-plot", "config.json", ["{run}", "--out", "{tmp}/figures"]),
    ("scape-plot", "metrics.csv", ["{run}", "--out", "{tmp}/figures"]),
    ("scape-report", "config.json", ["{tmp}/runs", "--out", "{tmp}/report"]),
    ("scape-report", "metrics.csv", ["{tmp}/runs", "--out", "{tmp}/report"]),
    ("scape-report", "eval.json", ["{run}", "--out", "{tmp}/report", "--no-plots"]),
    ("scape-report", "transfer.json", ["{run}", "--transfer", "--out", "{tmp}/report"]),
    ("scape-report", "page.md", ["{run}", "--out", "{tmp}/report", "--into", "{file}"]),
    ("scape-report", "config.json", ["{run}", "--transfer", "--out", "{tmp}/report"]),
    ("scape-eval", "policy.pt", ["--policy", "{file}", "--env", "toy", "--episodes", "1"]),
    ("scape-eval", "metrics.csv", ["--policy", "{run}/policy.pt", "--env", "toy", "--episodes",
                                   "1", "--json", "{tmp}/eval.json"]),
    ("scape-deploy", "robot policy.pt", ["--sim", "--policy", "{file}", "--duration", "1"]),
    ("scape-deploy", "motors.yaml", ["--dry-run", "--can", "nocan7", "--motors", "{file}",
                                     "--policy", "scripted:hold"]),
    ("scape-transfer", "robot policy.pt", ["--policy", "{file}", "--episodes", "1"]),
    ("scape-transfer", "motors.yaml", ["--policy", "scripted:hold", "--motors", "{file}",
                                       "--episodes", "1"]),
    ("scape-emulate", "motors.yaml", ["--can", "nocan7", "--motors", "{file}", "--duration", "1"]),
    ("scape-train", "config.json", ["--out", "{run}", "--resume", "--no-progress"]),
    ("scape-train", "checkpoint.pt", ["--out", "{run}", "--resume", "--no-progress"]),
    ("scape-train", "demos.npz", ["--env", "toy", "--epochs", "1", "--demos", "{file}", "--out",
                                  "{tmp}/new_run", "--no-compile", "--no-progress"]),
    ("scape-sweep", "config.json", ["--envs", "toy", "--methods", "scape", "--seeds", "0",
                                    "--out", "{tmp}/runs"]),
    ("scape-sweep", "metrics.csv", ["--envs", "toy", "--methods", "scape", "--seeds", "0",
                                    "--out", "{tmp}/runs"]),
    ("scape-sweep", "eval.json", ["--envs", "toy", "--methods", "scape", "--seeds", "0",
                                  "--out", "{tmp}/runs"]),
    ("scape-sweep", "demos.npz", ["--envs", "toy", "--methods", "scape", "--seeds", "1",
                                  "--out", "{tmp}/runs", "--demos", "{tmp}/sweep_demos"]),
]

# Where a command finds the file when it is not where the good folder keeps it.
PLACED = {("scape-sweep", "demos.npz"): "sweep_demos/toy_position_found_n100_unc.npz"}

MODULES = {"scape-train": "train", "scape-eval": "evaluate", "scape-plot": "plot",
           "scape-deploy": "deploy", "scape-emulate": "emulate", "scape-sweep": "sweep",
           "scape-report": "report", "scape-transfer": "transfer", "scape-demos": "demos"}


def _bad_versions(name: str) -> dict[str, Callable[[bytes], bytes]]:
    _, kind, extra = FILES[name]
    return {"foreign": lambda data: FOREIGN[kind], "empty": lambda data: b"",
            "truncated": _half, **extra}


CASES = [(prog, name, bad, argv) for prog, name, argv in COMMANDS for bad in _bad_versions(name)]


class _Worked(BaseException):
    """Raised where a command starts working: no command catches it."""


def _forbid_work(monkeypatch) -> None:
    """A refusal comes before the work: no trainer (its run directory), no env from Gymnasium,
    no Ray cluster."""
    def work(*args, **kwargs):
        raise _Worked("the command started working before it read its files")

    monkeypatch.setattr("scape.learner.trainer.Trainer.__init__", work)
    monkeypatch.setattr("gymnasium.make", work)
    monkeypatch.setattr("scape.sweep.cluster.connect", work)


def _snapshot(root: Path) -> dict:
    return {p: p.read_bytes() if p.is_file() else None for p in root.rglob("*")}


@pytest.mark.parametrize("prog,name,bad,argv", CASES,
                         ids=[f"{p}:{n}:{b}" for p, n, b, _ in CASES])
def test_a_bad_file_is_one_line_naming_it_and_nothing_is_written(prog, name, bad, argv, good,
                                                                  tmp_path, monkeypatch, capsys):
    shutil.copytree(good, tmp_path, dirs_exist_ok=True)
    where, _, _ = FILES[name]
    path = tmp_path / (PLACED.get((prog, name)) or where)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(_bad_versions(name)[bad]((good / where).read_bytes()))
    monkeypatch.chdir(tmp_path)
    _forbid_work(monkeypatch)
    before = _snapshot(tmp_path)
    main = importlib.import_module(f"scape.cli.{MODULES[prog]}").main
    with contextlib.redirect_stdout(io.StringIO()):
        status = main([a.format(run=tmp_path / RUN, file=path, tmp=tmp_path) for a in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"{prog}: ") and path.name in lines[0], lines[0]
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("name", FILES)
def test_each_reader_accepts_the_good_file(name, good):
    """The bad files are refused for what they are: each reader takes the good file."""
    from scape.input_files import read_checkpoint, read_demos, read_marked_page, read_motor_map
    from scape.input_files import read_policy
    from scape.report.transfer import _read as read_transfer
    from scape.run_dir import read_config, read_eval, read_metrics
    from scape.tasks import get_task

    run = good / RUN
    read = {"config.json": lambda: read_config(run), "metrics.csv": lambda: read_metrics(run),
            "eval.json": lambda: read_eval(run), "eval100.txt": lambda: read_eval(run),
            "transfer.json": lambda: read_transfer(run / "transfer.json"),
            "checkpoint.pt": lambda: read_checkpoint(run / "checkpoint.pt"),
            "policy.pt": lambda: read_policy(run / "policy.pt", "toy"),
            "robot policy.pt": lambda: read_policy(run / "policy.pt"),
            "demos.npz": lambda: read_demos(good / "demos.npz", get_task("toy")),
            "motors.yaml": lambda: read_motor_map(good / "motors.yaml"),
            "page.md": lambda: read_marked_page(good / "page.md", ["toy"])}
    assert read[name]() is not None


def test_the_legacy_evaluation_text_is_checked_too(good, tmp_path):
    from scape.run_dir import RunDirError, read_eval

    shutil.copytree(good / RUN, tmp_path / "run")
    (tmp_path / "run" / "eval.json").unlink()
    assert read_eval(tmp_path / "run").overall.rate == 1.0
    for bad in _bad_versions("eval100.txt").values():
        (tmp_path / "run" / "eval100.txt").write_bytes(bad((good / RUN / "eval100.txt").read_bytes()))
        with pytest.raises(RunDirError, match="eval100.txt"):
            read_eval(tmp_path / "run")


def test_a_metrics_line_being_written_is_left_out_and_a_damaged_one_refused(good, tmp_path):
    from scape.run_dir import RunDirError, read_metrics

    shutil.copytree(good / RUN, tmp_path / "run")
    path = tmp_path / "run" / "metrics.csv"
    text = path.read_text()
    header, row = text.splitlines()[:2]
    path.write_text(f"{header}\n{row}\n{row[: len(row) // 2]}")
    assert len(read_metrics(tmp_path / "run")) == 1
    path.write_text(f"{header}\n{row[: len(row) // 2]}\n{row}\n")
    with pytest.raises(RunDirError, match="line 2 is damaged"):
        read_metrics(tmp_path / "run")


# -- every file-reading option is in the table ---------------------------------------------------

INPUT_TYPES = ("input file", "input folder", "policy", "markdown_page", "demo_file")


def _reading_options(prog: str, monkeypatch) -> set[str]:
    from test_cli_arguments import parser_of

    parser = parser_of(prog, monkeypatch)
    return {(a.option_strings or [a.dest])[0] for a in parser._actions
            if not isinstance(a, argparse._HelpAction)
            and getattr(a.type, "__name__", "") in INPUT_TYPES}


def test_every_option_that_names_a_file_to_read_is_walked(monkeypatch):
    """An option whose value is a file or folder the command reads appears in COMMANDS, with the
    files it reads (run directories: their config.json and metrics.csv at least)."""
    walked = set()
    for prog, _, argv in COMMANDS:
        for i, value in enumerate(argv):
            if value.startswith(("{file}", "{run}", "{tmp}/runs")):
                walked.add((prog, argv[i - 1] if i and argv[i - 1].startswith("--") else "runs"))
    for prog in MODULES:
        for option in _reading_options(prog, monkeypatch):
            assert (prog, option) in walked, f"{prog} {option} reads a file no test gives it bad"


def test_the_input_checkers_keep_their_names():
    """The names test_every_option_that_names_a_file_to_read_is_walked looks for."""
    from scape.cli.report import markdown_page
    from scape.cli.train import demo_file

    assert {arguments.input_file.__name__, arguments.input_dir.__name__, arguments.policy.__name__,
            markdown_page.__name__, demo_file.__name__} == set(INPUT_TYPES)


def test_a_policy_is_checked_without_loading_torch(good, tmp_path):
    """scape-eval, -deploy and -transfer refuse a bad policy before torch loads (the cost of
    their --help): its metadata is read from the archive alone."""
    import subprocess
    import sys

    code = ("import sys; from scape.input_files import read_policy_metadata; "
            f"meta = read_policy_metadata({str(good / RUN / 'policy.pt')!r}); "
            "assert meta['env'] == 'toy', meta; assert 'torch' not in sys.modules")
    # from a neutral folder: in a source checkout "-c" would import the uncompiled package
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_a_task_sharing_its_env_class_reads_its_own_demonstrations(tmp_path):
    """nufingers-stiff records through NuFingers' env id with its transmission: accepted for
    that task, refused (by the transmission, not the id) for nufingers, refused for another env."""
    from scape.demos import save_demos
    from scape.input_files import InputFileError, read_demos
    from scape.tasks import get_task

    stiff = get_task("nufingers-stiff")
    path = save_demos(tmp_path / "stiff.npz", stiff.record_demos(1, 0))
    assert len(read_demos(path, stiff, {}, None, 1)["observation"]) == 1
    with pytest.raises(InputFileError, match="transmission='stiff_servo'"):
        read_demos(path, get_task("nufingers"), {}, None, 1)
    with pytest.raises(InputFileError, match="holds demonstrations of scape/NuFingers-v0"):
        read_demos(path, get_task("block"), {}, None, 1)
