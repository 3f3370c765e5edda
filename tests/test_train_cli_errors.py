"""scape-train refuses bad input with one line naming the option, and leaves existing runs alone."""
from __future__ import annotations

import json
from pathlib import Path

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
                                          ("--test-episodes", "0"), ("--threads", "0"),
                                          ("--pretrain-steps", "-1"), ("--batch-size", "1"),
                                          ("--n-demos", "0"), ("--save-every", "-1"),
                                          ("--policy-average", "1.5"),
                                          ("--policy-average", "-0.1"),
                                          ("--policy-average", "nan"),
                                          ("--stiffness-noise", "1.5"),
                                          ("--stiffness-noise", "-0.1"),
                                          ("--replay-k", "-1"), ("--random-eps", "1.5"),
                                          ("--random-eps", "-0.1")])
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
    assert "holds demonstrations of scape/Block-v0, not of env 'nufingers'" in err
    assert np.load(demos)["obs"].shape[0] == 1   # the file is left alone


@pytest.mark.parametrize("argv,needle", [
    (["--env-kwargs", "bogus=1"], "--env-kwargs bogus: not an option of env 'block'"),
    (["--env-kwargs", "goal_includes_force=maybe"], "--env-kwargs goal_includes_force: expected true or false"),
    (["--env-kwargs", "fragility_threshold=heavy"], "--env-kwargs fragility_threshold: expected a number"),
    (["--env-kwargs", "fragility_threshold=-3"], "fragility_threshold must be a finite number > 0"),
    (["--env-kwargs", "force_estimate=measured"], "force_estimate must be one of deflection, commanded"),
    (["--env-kwargs", "kick_axis"], "argument --env-kwargs: expected KEY=VALUE"),
    (["--env-kwargs", "kick_axis=x", "kick_axis=y"], "--env-kwargs kick_axis: given twice"),
    (["--demo-stiffness", "0"], "argument --demo-stiffness: must be found, paper or a number in (0, 1]"),
    (["--method", "position", "--demo-stiffness", "0.4"], "method 'position' does not clone them"),
    (["--method", "position", "--no-stiffness-cloning"], "not 'position'"),
    (["--method", "position", "--random-scope", "stiffness"], "method 'position' has none"),
    (["--method", "position", "--stiffness-noise", "0.3"], "method 'position' has none"),
    (["--regulator", "never", "--self-imitation", "successful"], "needs the imitation regulator"),
    (["--method", "rl", "--demo-uncertainties"], "method 'rl' has none"),
])
def test_env_and_method_options_are_checked_before_anything_is_written(tmp_path, capsys, argv, needle):
    err = _error(capsys, ["--env", "block", "--out", str(tmp_path / "run"), *argv])
    assert needle in err
    assert not (tmp_path / "run").exists()


def test_demos_of_another_goal_layout_are_refused(tmp_path, capsys):
    from scape.demos import save_demos
    from scape.tasks import get_task

    demos = save_demos(tmp_path / "goal-force.npz", get_task("block").record_demos(
        1, 0, goal_includes_force=True))
    err = _error(capsys, ["--env", "block", "--out", str(tmp_path / "run"), "--demos", str(demos),
                          "--epochs", "1", "--no-progress", "--no-compile"])
    assert "recorded with goal_includes_force=True, this env has goal_includes_force=False" in err


TOOLKIT = {"find_demo_stiffness": True, "demo_uncertainties": True, "n_demos": 100,
           "filter_margin": "td-error", "algorithm": "td3", "regulator": "never"}
LEARNER = {k: TOOLKIT[k] for k in ("algorithm", "regulator")}
CLONING = {"n_demos": 100, "demo_uncertainties": True, **LEARNER}


@pytest.mark.parametrize("env", ["nufingers", "block", "chip", "nufingers-stiff"])
def test_every_task_trains_the_one_default_method(env):
    """The defaults are the library's, the same for every task, kept where the method admits
    them: no stiffness search for position control, no demonstrations for RL from scratch, no
    Q-filter option without the filter; --paper is the paper's method (TrainConfig's own
    defaults)."""
    from scape.learner.configuration import resolve_train_config

    def defaults(**given):
        return {k: v for k, v in resolve_train_config({"env": env, **given}, given.pop("paper", False)).items()
                if k not in ("env", "method", "paper")}

    assert defaults() == TOOLKIT
    assert defaults(method="position") == {**CLONING, "filter_margin": "td-error"}
    assert defaults(method="il") == {"find_demo_stiffness": True, **CLONING}
    assert defaults(method="rl") == LEARNER
    assert defaults(paper=True) == {}
    # a default yields to a given option it cannot stand beside
    assert defaults(self_imitation="successful") == {
        **{k: v for k, v in TOOLKIT.items() if k != "regulator"}, "self_imitation": "successful"}
    without_search = {k: v for k, v in TOOLKIT.items() if k != "find_demo_stiffness"}
    assert defaults(demo_stiffness=0.4) == {**without_search, "demo_stiffness": 0.4}
    assert defaults(demo_rungs=5) == {**without_search, "demo_rungs": 5}


def test_demo_stiffness_words_set_the_search_or_the_papers_augmentation():
    """--demo-stiffness found | paper | K: one option, the TrainConfig fields it stands for."""
    from scape.cli.train import _given, _parser

    def given(*argv):
        return {k: v for k, v in _given(_parser().parse_args(list(argv))).items()
                if k in ("find_demo_stiffness", "demo_stiffness")}

    assert given() == {}
    assert given("--demo-stiffness", "found") == {"find_demo_stiffness": True, "demo_stiffness": 0.0}
    assert given("--demo-stiffness", "paper") == {"find_demo_stiffness": False, "demo_stiffness": 0.0}
    assert given("--demo-stiffness", "0.3") == {"find_demo_stiffness": False, "demo_stiffness": 0.3}


def test_task_folders_hold_no_learner_options_and_import_no_other_task():
    """A task supplies facts only; nothing outside scape/cli imports scape/cli (but the package's
    own __init__, which installs the commands' signal rules before its heavy imports)."""
    import ast
    from dataclasses import fields

    import scape
    from scape.learner.trainer import TrainConfig
    from scape.tasks import TASK_PACKAGES, Task

    assert not {f.name for f in fields(Task)} & {f.name for f in fields(TrainConfig)} - {"steps"}
    root = Path(scape.__file__).parent
    for path in root.rglob("*.py"):
        tree = ast.parse(path.read_text())
        imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                    and node.module} | {alias.name for node in ast.walk(tree)
                                        if isinstance(node, ast.Import) for alias in node.names}
        part = path.relative_to(root).parts
        if part[0] != "cli" and part != ("__init__.py",):
            assert not any(m == "scape.cli" or m.startswith("scape.cli.") for m in imported), path
        if part[0] == "tasks" and len(part) > 2:
            others = {f"scape.tasks.{t}" for t in TASK_PACKAGES if t != part[1]}
            assert not any(m in others or m.startswith(tuple(o + "." for o in others))
                           for m in imported), path


def test_pretraining_without_demonstrations_is_refused(tmp_path, capsys):
    err = _error(capsys, ["--method", "rl", "--pretrain-steps", "100", "--out", str(tmp_path / "run")])
    assert "--pretrain-steps trains on the demonstrations; method 'rl' has none" in err
    assert not (tmp_path / "run").exists()


def test_n_demos_without_demonstrations_is_refused(tmp_path, capsys):
    err = _error(capsys, ["--method", "rl", "--n-demos", "100", "--out", str(tmp_path / "run")])
    assert "--n-demos applies to methods that clone demonstrations; method 'rl' has none" in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("extra,message", [
    (["--env", "block", "--paper"], "--q-filter-critic second asks td3's second critic"),
    (["--env", "block", "--method", "il"], "--q-filter-critic applies to methods with the Q-filter"),
])
def test_q_filter_critic_where_it_cannot_apply_is_refused(tmp_path, capsys, extra, message):
    err = _error(capsys, [*extra, "--q-filter-critic", "second", "--out", str(tmp_path / "run")])
    assert message in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("extra,message", [
    (["--method", "il"], "--q-filter-margin applies to methods with the Q-filter, not 'il'"),
    (["--method", "rl"], "--q-filter-margin applies to methods with the Q-filter, not 'rl'"),
])
def test_q_filter_margin_without_the_q_filter_is_refused(tmp_path, capsys, extra, message):
    err = _error(capsys, ["--env", "chip", *extra, "--q-filter-margin", "td-error",
                          "--out", str(tmp_path / "run")])
    assert message in err
    assert not (tmp_path / "run").exists()


def test_demo_file_of_another_env_version_is_refused(tmp_path, capsys):
    """A demonstration file recorded before the env changed what its goals or rewards mean is
    refused, not cloned with stale achieved goals."""
    from scape.demos import save_demos
    from scape.tasks.block.demos import record_demos

    demos = record_demos(n=1, seed=0)
    demos.metadata["env_version"] = -1
    path = save_demos(tmp_path / "old.npz", demos)
    err = _error(capsys, ["--env", "block", "--epochs", "1", "--out", str(tmp_path / "run"),
                          "--demos", str(path), "--no-compile", "--no-progress", "--paper"])
    assert "recorded with version -1 of scape/Block-v0, this is version 0" in err


def test_demos_recorded_without_the_uncertainties_are_refused_where_they_are_asked_for(tmp_path, capsys):
    from scape.demos import save_demos
    from scape.tasks import get_task

    demos = save_demos(tmp_path / "clean.npz", get_task("block").record_demos(1, 0))
    err = _error(capsys, ["--env", "block", "--out", str(tmp_path / "run"), "--demos", str(demos),
                          "--demo-stiffness", "paper", "--n-demos", "1", "--demo-uncertainties",
                          "--epochs", "1", "--no-progress", "--no-compile"])
    assert "were recorded without the env's uncertainties" in err
    assert not (tmp_path / "run").exists()
