"""scape-report: tables and plots from tiny real runs, eval.json and the older eval100.txt, the
sections it replaces in a results page, and bad input."""
from __future__ import annotations

import contextlib
import io
import json

import pytest

from learner_toy_env import register_toy
from scape.cli import evaluate as eval_cli
from scape.cli import report as report_cli
from scape.learner.trainer import TrainConfig, Trainer
from scape.run_dir import read_eval, read_metrics

register_toy()


def _eval(run, *extra) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert eval_cli.main(["--policy", str(run / "policy.pt"), "--env", "toy",
                              "--episodes", "20", *extra]) == 0
    return out.getvalue()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Three toy runs of 2 epochs: scape seed 1 evaluated with --json (its printed text kept as
    printed.txt), rl seed 0 with the printed text only as eval100.txt (as runs evaluated before
    --json existed), rl seed 2 not evaluated."""
    root = tmp_path_factory.mktemp("runs")
    demos = root / "demos.npz"
    for method, seed in (("scape", 1), ("rl", 0), ("rl", 2)):
        cfg = TrainConfig(env="toy", method=method, seed=seed, epochs=2, cycles=2, batches=2,
                          test_episodes=2, hidden=16, threads=1, demos=str(demos))
        Trainer(root / "toy" / f"{method}_s{seed}", cfg, progress=False).train()
    run = root / "toy" / "scape_s1"
    (run / "printed.txt").write_text(_eval(run, "--json", str(run / "eval.json")))
    (root / "toy" / "rl_s0" / "eval100.txt").write_text(_eval(root / "toy" / "rl_s0"))
    return root


def test_eval_json_and_eval100_text_read_the_same(runs, tmp_path):
    run = runs / "toy" / "scape_s1"
    stored = json.loads((run / "eval.json").read_text())
    assert stored["episodes"] == 20 and stored["env_steps"] == int(read_metrics(run)[-1]["env_steps"])
    legacy = read_eval(runs / "toy" / "rl_s0")
    assert legacy is not None and legacy.episodes == 20 and legacy.env_steps is None
    # the same evaluation stored and printed: both readers agree to the printed precision
    copy = tmp_path / "run"
    copy.mkdir()
    (copy / "eval100.txt").write_text((run / "printed.txt").read_text())
    from_json, from_text = read_eval(run), read_eval(copy)
    for name in ("task", "safety", "overall"):
        a, b = getattr(from_text, name), getattr(from_json, name)
        assert abs(a.rate - b.rate) < 5e-4 and abs(a.low - b.low) < 5e-4 and abs(a.high - b.high) < 5e-4
    assert abs(from_text.mean_k - from_json.mean_k) <= 5e-3 * max(1.0, abs(from_json.mean_k))


def test_report_writes_table_plots_and_page_section(runs, tmp_path):
    page = tmp_path / "results.md"
    page.write_text("# Results\n\n<!-- scape-report: toy -->\nold table\n"
                    "<!-- /scape-report: toy -->\n\nprose stays\n")
    out = tmp_path / "figures"
    assert report_cli.main([str(runs), "--out", str(out), "--into", str(page)]) == 0
    table = (out / "table.md").read_text()
    lines = table.splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[:8] == ["method", "env options", "seed", "env steps", "wall s", "task (20 ep.)",
                          "safety (20 ep.)", "overall (20 ep.)"]
    rows = [[c.strip() for c in li.strip("|").split("|")] for li in lines[2:]]
    rows = [[r[0]] + r[2:] for r in rows]   # without the env options column (default: "-")
    assert all(li.split("|")[2].strip() == "-" for li in lines[2:])
    assert [(r[0], r[1]) for r in rows] == [("scape", "1"), ("rl", "0"), ("rl", "2")]  # preset order
    scape_eval = read_eval(runs / "toy" / "scape_s1")
    assert rows[0][6] == str(scape_eval.overall) and rows[0][4] == str(scape_eval.task)
    assert rows[0][7] == str(scape_eval.broken)
    assert rows[1][6] == str(read_eval(runs / "toy" / "rl_s0").overall)
    assert rows[1][7] == "-"                                           # older text: not recorded
    assert rows[2][4:12] == ["-"] * 8                                  # not evaluated
    metrics = read_metrics(runs / "toy" / "rl_s2")
    assert rows[2][2] == metrics[-1]["env_steps"]
    assert rows[2][15] == f"{min(float(r['explore_safety_success']) for r in metrics):.2f}"
    assert rows[2][20] == metrics[-1]["regulator_source"]
    for name in ("success.png", "exploration.png", "force.png", "stiffness.png", "q.png",
                 "stiffness_contact.png"):                      # from scape_s1's eval.json traces
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert len(scape_eval.traces) == 20 and set(scape_eval.traces[0]) == {"k", "contact"}
    text = page.read_text()
    assert "old table" not in text and table in text and text.endswith("prose stays\n")
    assert text.startswith("# Results\n\n<!-- scape-report: toy -->\n| method |")


@pytest.mark.parametrize("make_args,needle", [
    (lambda t, r: [str(t / "nothing"), "--out", str(t / "o")], "no such folder"),
    (lambda t, r: [str(t), "--out", str(t / "o")], "no run directory"),
    (lambda t, r: [str(r), "--out", str(t / "page.md")], "is a file"),
    (lambda t, r: [str(r), "--out", str(t / "o"), "--into", str(t / "page.md"), "--name", "x"],
     "needs exactly one line '<!-- scape-report: x -->'"),
])
def test_bad_input_gives_one_line_and_exit_2(runs, tmp_path, capsys, make_args, needle):
    capsys.readouterr()
    (tmp_path / "page.md").write_text("no markers\n")
    assert report_cli.main(make_args(tmp_path, runs)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("scape-report: error: ") and needle in err
    assert (tmp_path / "page.md").read_text() == "no markers\n"


def test_eval_json_into_a_missing_folder_is_refused_before_any_episode(runs, tmp_path, capsys):
    capsys.readouterr()
    target = tmp_path / "missing" / "eval.json"
    assert eval_cli.main(["--policy", str(runs / "toy" / "rl_s2" / "policy.pt"), "--episodes", "1",
                          "--json", str(target)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("scape-eval: error: argument --json") and not captured.out
    assert not target.parent.exists()


def test_the_table_counts_every_workers_test_episodes(tmp_path):
    """An 8-worker run evaluates 8 x test_episodes per epoch; the header says so."""
    from scape.report.tables import summarize, table

    run = tmp_path / "scape_s0"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(
        {"train": {"env": "nufingers", "method": "scape", "seed": 0, "test_episodes": 10,
                   "workers": 8}}))
    (run / "metrics.csv").write_text("epoch,env_steps,wall_time_s,eval_overall_success\n"
                                     "1,1500,30.5,0.8875\n")
    summary = summarize(run)
    assert summary.test_episodes == 80
    assert "last epoch overall (80 ep.)" in table([summary])


def test_a_td3_run_is_named_and_sorted_beside_its_preset(tmp_path):
    from scape.report.tables import summarize, table

    for name, train in (("rl_s0", {"method": "rl"}), ("td3_s0", {"method": "scape", "algorithm": "td3"}),
                        ("scape_s0", {"method": "scape", "algorithm": "ddpg"})):
        run = tmp_path / name
        run.mkdir()
        (run / "config.json").write_text(json.dumps({"train": {"env": "nufingers", "seed": 0, **train}}))
        (run / "metrics.csv").write_text("epoch,env_steps,wall_time_s,eval_overall_success\n1,1500,30,0.5\n")
    rows = table([summarize(tmp_path / n) for n in ("rl_s0", "td3_s0", "scape_s0")]).splitlines()[2:]
    assert [r.split("|")[1].strip() for r in rows] == ["scape", "scape (td3)", "rl"]


def test_a_run_cloning_demos_at_a_held_stiffness_or_with_uncertainties_says_so(tmp_path):
    from scape.demos import record_demos
    from scape.demos.schema import save_demos
    from scape.report.tables import summarize, table
    from scape.tasks.nufingers.demos import NuFingersDemoScript

    held = save_demos(tmp_path / "held.npz", record_demos(
        "scape/NuFingersStiffServo-v0", "v0", NuFingersDemoScript(), n=1, held_stiffness=0.004))
    noisy = save_demos(tmp_path / "noisy.npz", record_demos(
        "scape/NuFingersStiffServo-v0", "v0", NuFingersDemoScript(), n=1, uncertainties=True,
        max_attempts=20))
    names = ("held_s0", "noisy_s0", "gone_s0")
    for name, demos in zip(names, (str(held), str(noisy), str(tmp_path / "moved.npz"))):
        run = tmp_path / name
        run.mkdir()
        (run / "config.json").write_text(json.dumps(
            {"train": {"env": "nufingers-stiff", "seed": 0, "method": "scape", "demos": demos}}))
        (run / "metrics.csv").write_text("epoch,env_steps,wall_time_s,eval_overall_success\n1,1500,30,0.5\n")
    rows = table([summarize(tmp_path / n) for n in names]).splitlines()[2:]
    assert sorted(r.split("|")[1].strip() for r in rows) == [
        "scape", "scape (demos at k = 0.004 k_max)", "scape (demos with uncertainties)"]


def test_method_options_env_options_and_the_regulator_switch_are_named(tmp_path):
    """The screen's configurations are told apart: method options in the method column, the env
    options in their own column, and the epoch the regulator switched to self-imitation."""
    from scape.report.tables import summarize, table

    runs = {"opts_s0": {"method": "scape", "clone_stiffness": False, "regulator": "never",
                        "demo_stiffness": 0.4, "env_kwargs": {"goal_includes_force": True,
                                                               "force_estimate": "commanded"}},
            "sil_s0": {"method": "scape", "self_imitation": "successful", "policy_average": 0.4},
            "pre_s0": {"method": "il", "pretrain_steps": 5000, "batch_size": 2048,
                       "n_demos": 100},
            "margin_s0": {"method": "scape", "algorithm": "td3", "filter_critic": "second",
                          "filter_margin": "td-error"},
            "qterm_s0": {"method": "scape", "q_term": "normalized", "stiffness_noise": 0.3},
            "noher_s0": {"method": "scape", "replay_k": 0},
            "herk1_s0": {"method": "scape", "replay_k": 1, "random_eps": 0.0}}
    for name, train in runs.items():
        run = tmp_path / name
        run.mkdir()
        (run / "config.json").write_text(json.dumps({"train": {"env": "block", "seed": 0, **train}}))
        (run / "metrics.csv").write_text("epoch,env_steps,wall_time_s,eval_overall_success,"
                                         "regulator_source\n1,1000,30,0.5,demo\n2,2000,60,0.7,replay\n"
                                         "3,3000,90,0.8,replay\n")
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[1:-1]]
            for r in table([summarize(tmp_path / n) for n in runs]).splitlines()[2:]}
    opts = rows["scape (demos at k = 0.4 k_max, no stiffness cloning, regulator never switches)"]
    assert opts[1] == "force_estimate=commanded goal_includes_force=true"
    assert opts[-1] == "replay (from epoch 2)"
    assert "scape (self-imitation from successful episodes, policy averaged over the last 40%)" in rows
    assert "il (pre-trained 5000 steps, 100 demos, batch 2048)" in rows
    assert "scape (td3, Q-filter on the second critic, Q-filter margin: td-error)" in rows
    assert "scape (stiffness noise 0.3, Q term normalized)" in rows
    assert "scape (no HER)" in rows and "scape (random actions 0, HER k = 1)" in rows
