"""Training end to end: learning on the toy env, the CLI, checkpoints, resume, errors, plots."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from learner_toy_env import register_toy
from scape.cli import evaluate as eval_cli
from scape.cli import plot as plot_cli
from scape.cli import train as train_cli
from scape.learner.configuration import resolve_train_config
from scape.learner.trainer import METRIC_COLUMNS, TrainConfig, Trainer

register_toy()

# one torch thread: the tests share the machine with other work (see docs/learner.md on threads)
SMALL = ["--env", "toy", "--epochs", "2", "--cycles", "3", "--batches", "5", "--test-episodes", "3",
         "--no-progress", "--threads", "1", "--no-compile"]
COMPILED = [a for a in SMALL if a != "--no-compile"]   # about 20 s of compiling: one test only


def _rows(run):
    with open(run / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("matmul_dtype", ["float32", "bfloat16"])
def test_rl_learns_the_toy_task_quickly(tmp_path, matmul_dtype):
    """Fails if learning is broken: DDPG + HER from scratch must reach the goals."""
    cfg = TrainConfig(env="toy", method="rl", seed=3, epochs=8, cycles=10, batches=40,
                      test_episodes=20, hidden=64, threads=1,
                      matmul_dtype=matmul_dtype)   # 3200 small updates: ~15 s
    Trainer(tmp_path / "run", cfg, progress=False).train()
    rows = _rows(tmp_path / "run")
    final = np.mean([float(r["eval_task_success"]) for r in rows[-2:]])
    assert final >= 0.85, [r["eval_task_success"] for r in rows]
    first = float(rows[0]["eval_task_success"])
    assert final > first or first >= 0.85


def test_cli_train_eval_plot_end_to_end(tmp_path, capsys):
    run = tmp_path / "run"
    demos = tmp_path / "demos.npz"
    assert train_cli.main(COMPILED + ["--out", str(run), "--demos", str(demos)]) == 0
    assert demos.is_file()                                       # made on the fly
    for name in ("config.json", "metrics.csv", "checkpoint.pt", "policy.pt"):
        assert (run / name).is_file(), name
    assert any(p.name.startswith("events.out.tfevents") for p in run.iterdir())
    rows = _rows(run)
    assert len(rows) == 2 and list(rows[0]) == METRIC_COLUMNS
    assert rows[-1]["regulator_source"] in ("demo", "replay")
    assert int(rows[-1]["env_steps"]) == 2 * 3 * 15
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    assert state["epoch"] == 2 and state["buffer"]["size"] == 6
    config = json.loads((run / "config.json").read_text())
    assert config["method"]["stages"][0]["q_filter"] is True
    assert config["train"]["matmul_dtype"] in ("float32", "bfloat16")   # 'auto' resolved

    capsys.readouterr()
    assert eval_cli.main(["--policy", str(run / "policy.pt"), "--env", "toy",
                          "--episodes", "5"]) == 0
    out = capsys.readouterr().out
    for name in ("task", "safety", "overall"):
        assert f"{name:8s} success" in out
    assert "95% CI" in out

    figs = tmp_path / "figs"
    assert plot_cli.main([str(run), str(run), "--out", str(figs)]) == 0
    for name in ("success.png", "force.png", "stiffness.png", "q.png"):
        assert (figs / name).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("algorithm", ["ddpg", "td3"])
def test_resume_continues_exactly(tmp_path, algorithm):
    demos = tmp_path / "demos.npz"
    straight = tmp_path / "straight"
    # 15 updates an epoch: td3's delayed actor steps fall on other updates in the second epoch
    args = ["--env", "toy", "--cycles", "3", "--batches", "5", "--test-episodes", "2",
            "--no-progress", "--threads", "1", "--no-compile", "--demos", str(demos),
            "--algorithm", algorithm]
    assert train_cli.main(args + ["--epochs", "3", "--out", str(straight)]) == 0
    # simulate a run killed after epoch 2: keep the epoch-2 state of a fresh run
    killed = tmp_path / "killed"
    cfg = TrainConfig(**resolve_train_config(dict(
        env="toy", method="scape", epochs=2, cycles=3, batches=5, test_episodes=2,
        demos=str(demos), threads=1, algorithm=algorithm)))       # scape-train's defaults
    Trainer(killed, cfg, progress=False).train()
    conf = json.loads((killed / "config.json").read_text())
    conf["train"]["epochs"] = 3
    (killed / "config.json").write_text(json.dumps(conf))
    assert train_cli.main(["--out", str(killed), "--resume", "--no-progress"]) == 0  # threads from config
    a = torch.load(straight / "checkpoint.pt", weights_only=True)
    b = torch.load(killed / "checkpoint.pt", weights_only=True)
    keys = ("actor", "critic", "critic_target") + (("critic2", "critic2_target") * (algorithm == "td3"))
    assert a["agent"]["updates"] == b["agent"]["updates"] == 45
    for key in keys:
        for name, tensor in a["agent"][key].items():
            torch.testing.assert_close(b["agent"][key][name], tensor, rtol=0, atol=0)
    ra, rb = _rows(straight), _rows(killed)
    assert len(rb) == 3
    for x, y in zip(ra, rb):
        for col in ("eval_task_success", "explore_safety_success", "mean_q", "env_steps"):
            assert x[col] == y[col]


@pytest.mark.parametrize("argv,needle", [
    (["--env", "nosuchenv"], "unknown env"),
    (["--env", "toy", "--method", "nosuch"], "unknown method"),
    (["--env", "toy", "--resume"], "no run to resume"),
])
def test_bad_input_gives_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    code = train_cli.main(argv + ["--out", str(tmp_path / "r"), "--no-progress", "--threads", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and needle in err and len(err.splitlines()) == 1


def test_corrupt_inputs_exit_2(tmp_path, capsys):
    run = tmp_path / "run"
    demos = tmp_path / "demos.npz"
    assert train_cli.main(SMALL + ["--epochs", "1", "--out", str(run), "--demos", str(demos)]) == 0
    capsys.readouterr()
    (run / "checkpoint.pt").write_bytes(b"not a checkpoint")
    assert train_cli.main(["--out", str(run), "--resume", "--no-progress"]) == 2
    assert "is not a scape-train checkpoint" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    assert train_cli.main(SMALL + ["--out", str(tmp_path / "r2"), "--demos", str(bad)]) == 2
    assert "is not a SCAPE demonstration file" in capsys.readouterr().err
    assert eval_cli.main(["--policy", str(tmp_path / "missing.pt"), "--env", "toy"]) == 2
    assert eval_cli.main(["--policy", str(bad), "--env", "toy"]) == 2
    assert eval_cli.main(["--policy", str(run / "policy.pt"), "--env", "nufingers"]) == 2
    assert "not 'nufingers'" in capsys.readouterr().err
    assert plot_cli.main([str(tmp_path / "nothing"), "--out", str(tmp_path / "f")]) == 2


def test_imitation_regulator_switches_once_and_logs(tmp_path):
    demos = tmp_path / "demos.npz"
    cfg = TrainConfig(env="toy", method="scape", epochs=1, cycles=1, batches=1, test_episodes=1,
                      demos=str(demos), regulator="latest")    # the authors' rule (the Wilson
    tr = Trainer(tmp_path / "run", cfg, progress=False)           # rule: test_learner_workers.py)
    tr._setup_stage()
    tr.buffer.store(tr.demo_buffer.state_dict() and {
        "observation": tr.demo_buffer.obs[0], "achieved_goal": tr.demo_buffer.ag[0],
        "desired_goal": tr.demo_buffer.g[0], "action": tr.demo_buffer.u[0],
        "info": {k: v[0] for k, v in tr.demo_buffer.info.items()}})
    tr.regulator.record(round(tr.spec.sr_ref * 100) - 1, 100)
    assert tr._cloning_source() is tr.demo_buffer
    tr.regulator.record(round(tr.spec.sr_ref * 100), 100)
    assert tr._cloning_source() is tr.buffer and tr.regulator_source == "replay"
    tr.regulator.record(0, 100)                                    # irreversible
    assert tr._cloning_source() is tr.buffer
    assert "self-imitation" in (tmp_path / "run" / "events.log").read_text()
    # without the regulator (il-qf) the demos stay the cloning source
    cfg2 = TrainConfig(env="toy", method="il-qf", epochs=1, cycles=1, batches=1, test_episodes=1,
                       demos=str(demos))
    tr2 = Trainer(tmp_path / "run2", cfg2, progress=False)
    tr2._setup_stage()
    tr2.regulator.record(10, 10)
    assert tr2._cloning_source() is tr2.demo_buffer


def test_presets_follow_the_paper():
    from scape.learner.presets import METHODS
    s = {n: m.stages[0] for n, m in METHODS.items()}
    assert (s["scape"].control, s["scape"].demos, s["scape"].q_filter, s["scape"].regulator) == \
        ("stiffness", "augmented", True, True)
    assert (s["position"].control, s["position"].demos) == ("position", "position")
    assert s["rl"].demos is None and (s["rl"].noise_eps, s["rl"].random_eps) == (0.2, 0.3)
    assert (s["scape"].noise_eps, s["scape"].random_eps) == (0.1, 0.1)
    assert (s["il"].q_filter, s["il"].regulator) == (False, False)
    assert (s["il-ir"].q_filter, s["il-ir"].regulator) == (False, True)
    assert (s["il-qf"].q_filter, s["il-qf"].regulator) == (True, False)
    h = METHODS["hybrid"].stages
    assert h[0].control == "position" and not h[0].force_penalty
    assert h[1].control == "stiffness" and h[1].force_penalty and h[1].frozen_base


def test_hybrid_runs_both_stages(tmp_path):
    run = tmp_path / "run"
    assert train_cli.main(SMALL + ["--method", "hybrid", "--epochs", "1", "--out", str(run),
                                   "--demos", str(tmp_path / "d.npz")]) == 0
    rows = _rows(run)
    assert [r["stage"] for r in rows] == ["1", "2"]
    assert (run / "stage1_policy.pt").is_file()
    from scape.learner.export import load_policy
    policy, meta = load_policy(run / "policy.pt")
    assert meta["control"] == "stiffness" and meta["action_dim"] == 3
    base, _ = load_policy(run / "stage1_policy.pt")
    o, g = torch.zeros(4), torch.zeros(1)
    torch.testing.assert_close(policy(o, g)[:1], base(o[:2], g))


def test_nufingers_cli_short_training(tmp_path):
    """CI: two short epochs on NuFingers through the installed entry point."""
    pytest.importorskip("scape.tasks.nufingers.env")
    run = tmp_path / "run"
    scripts = Path(sys.executable).parent
    cmd = [str(scripts / "scape-train"), "--env", "nufingers", "--epochs", "2",
           "--cycles", "2", "--batches", "5", "--test-episodes", "2", "--out", str(run),
           "--demos", str(tmp_path / "demos.npz"), "--no-progress", "--threads", "1"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert len(_rows(run)) == 2 and (run / "policy.pt").is_file()
    ev = subprocess.run([str(scripts / "scape-eval"), "--policy",
                         str(run / "policy.pt"), "--env", "nufingers", "--episodes", "2"],
                        capture_output=True, text=True, timeout=300)
    assert ev.returncode == 0, ev.stderr[-2000:]
    assert "overall  success" in ev.stdout




def test_self_imitation_of_successful_episodes_clones_only_them(tmp_path, monkeypatch):
    """--self-imitation successful: once the regulator switches, the cloning rows come from the
    exploration episodes that ended in overall success (the demonstrations while there is none),
    and that buffer survives a resume."""
    from scape.learner.regulator import ImitationRegulator

    monkeypatch.setattr(ImitationRegulator, "reached", lambda self: True)   # switch at once
    cfg = TrainConfig(env="toy", method="scape", epochs=3, cycles=3, batches=2, test_episodes=2,
                      hidden=16, self_imitation="successful", demos=str(tmp_path / "d.npz"))
    trainer = Trainer(tmp_path / "run", cfg, progress=False)
    trainer.train()
    rows = list(csv.DictReader(open(tmp_path / "run" / "metrics.csv")))
    successes = round(sum(float(r["explore_overall_success"]) for r in rows) * cfg.cycles)
    assert trainer.regulator_source == "replay"
    assert trainer.success_buffer.size == successes
    source = trainer._cloning_source()
    assert source is (trainer.success_buffer if successes else trainer.demo_buffer)
    state = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=True)
    assert state["success_buffer"] is not None


def test_pretraining_clones_the_demonstrations_before_exploring(tmp_path):
    """--pretrain-steps: before the first exploration episode the actor has cloned the
    demonstrations (every row, no Q-filter) and the critic has learnt their returns; the run
    says so in events.log, and a resumed run does not pre-train again."""
    cfg = TrainConfig(env="toy", method="scape", epochs=1, cycles=2, batches=5, test_episodes=2,
                      hidden=32, pretrain_steps=300, demos=str(tmp_path / "d.npz"))
    trainer = Trainer(tmp_path / "run", cfg, progress=False)
    trainer._setup_stage()
    demo = trainer.demo_buffer.sample(512, trainer.rng, trainer.reward_fn, trainer.future_p)
    o, g, u, r = (torch.from_numpy(demo[k]) for k in ("o", "g", "u", "r"))

    def errors() -> tuple[float, float]:
        agent = trainer.agent
        with torch.no_grad():
            clone = float((agent.policy(o, g) - u).square().sum(-1).mean())
            q = agent.critic(agent.inputs(o, g), u).squeeze(-1)
        return clone, float((q - r / (1.0 - agent.cfg.gamma)).abs().mean())

    clone_before, _ = errors()
    updates_before = trainer.agent.updates
    trainer._pretrain()
    clone_after, _ = errors()
    assert trainer.agent.updates - updates_before == 300
    assert clone_after < 0.3 * clone_before
    with torch.no_grad():   # the demos' Q values are negative returns, not the initial ~0
        assert float(trainer.agent.critic(trainer.agent.inputs(o, g), u).mean()) < -0.5
    assert "pre-trained on the demonstrations, 300 gradient steps" in \
        (tmp_path / "run" / "events.log").read_text()

    Trainer(tmp_path / "run2", cfg, progress=False).train()            # epoch 1
    log = tmp_path / "run2" / "events.log"
    assert log.read_text().count("pre-trained") == 1
    more = TrainConfig(**{**cfg.__dict__, "epochs": 2})
    Trainer(tmp_path / "run2", more, progress=False, resume=True).train()   # epoch 2
    assert len(_rows(tmp_path / "run2")) == 2
    assert log.read_text().count("pre-trained") == 1


def test_pretraining_needs_demonstrations(tmp_path):
    from scape.learner.trainer import TrainError

    with pytest.raises(TrainError, match="--pretrain-steps trains on the demonstrations; method 'rl'"):
        Trainer(tmp_path / "run", TrainConfig(env="toy", method="rl", pretrain_steps=10),
                progress=False)
    assert not (tmp_path / "run").exists()


def test_restore_gives_the_run_as_its_checkpoint_left_it(tmp_path):
    """Trainer.restore (what analyses of a run build on): the last checkpoint's networks and
    buffers, the run's own config; a directory without a run is one TrainError."""
    from scape.learner.trainer import TrainError

    cfg = TrainConfig(env="toy", method="scape", epochs=1, cycles=2, batches=3, test_episodes=1,
                      hidden=32, threads=1, compile=False, demos=str(tmp_path / "d.npz"))
    trained = Trainer(tmp_path / "run", cfg, progress=False)
    trained.train()
    restored = Trainer.restore(tmp_path / "run")
    assert restored.cfg == trained.cfg and restored.epoch == 1
    for name, tensor in trained.agent.state_dict().items():
        if isinstance(tensor, torch.Tensor):
            assert torch.equal(tensor, restored.agent.state_dict()[name]), name
    assert restored.buffer.size == trained.buffer.size > 0
    assert np.array_equal(restored.demo_buffer.u, trained.demo_buffer.u)
    with pytest.raises(TrainError, match="holds no run"):
        Trainer.restore(tmp_path / "empty")
    (tmp_path / "damaged").mkdir()
    (tmp_path / "damaged" / "config.json").write_text("{not json")
    with pytest.raises(TrainError, match="is damaged; start a new run"):
        Trainer.restore(tmp_path / "damaged")


def test_n_demos_sets_the_demonstrations_cloned_and_refuses_a_smaller_file(tmp_path, capsys):
    """--n-demos N: the run makes and clones N demonstration episodes (its own default file,
    never the 25-episode one), keeps N in config.json, and refuses a --demos file with fewer
    episodes in one line instead of cloning what the file has. By default the N are the script
    at the stiffness the ladder's search found (kept in the file); on the ladder (--demo-rungs)
    each of N position-control ones is replayed at every rung: the buffer holds N x rungs."""
    from scape.cli.train import main
    from scape.demos import read_demo_metadata, stiffness_ladder

    out, demos = tmp_path / "run", tmp_path / "d.npz"
    assert main(SMALL + ["--method", "il", "--epochs", "1", "--n-demos", "3",
                         "--demos", str(demos), "--out", str(out)]) == 0
    assert np.load(demos)["obs"].shape[0] == 3
    meta = read_demo_metadata(demos)
    assert meta["held_stiffness"] == stiffness_ladder(0.04)[1]        # the toy's stiffest safe rung
    assert [rung["safe"] for rung in meta["stiffness_search"]] == [0, 3]
    assert json.loads((out / "config.json").read_text())["train"]["n_demos"] == 3
    assert Trainer.restore(out).demo_buffer.size == 3
    capsys.readouterr()
    ladder = tmp_path / "ladder"
    assert main(SMALL + ["--method", "il", "--epochs", "1", "--n-demos", "3", "--demo-rungs", "5",
                         "--demos", str(tmp_path / "position.npz"), "--out", str(ladder)]) == 0
    assert Trainer.restore(ladder).demo_buffer.size == 3 * 5
    assert main(SMALL + ["--method", "il", "--epochs", "1", "--n-demos", "4",
                         "--demos", str(demos), "--out", str(tmp_path / "more")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "hold 3 episodes, the run clones 4 (--n-demos)" in err
    assert not (tmp_path / "more" / "checkpoint.pt").exists()


def test_a_recorded_demonstration_file_does_not_depend_on_the_run_seed(tmp_path):
    """The file a run records when it is missing starts from scape-demos' seed, not the run's:
    runs of two seeds record the same demonstrations, so a run's result never depends on which
    run of a sweep made the shared file."""
    from scape.cli.train import main
    from scape.demos.schema import DEMO_SEED

    files = {seed: tmp_path / f"demos_{seed}.npz" for seed in (DEMO_SEED, DEMO_SEED + 5)}
    for seed, demos in files.items():
        assert main(SMALL + ["--method", "il", "--epochs", "1", "--n-demos", "3", "--seed", str(seed),
                             "--demos", str(demos), "--out", str(tmp_path / f"run_{seed}")]) == 0
    first, second = (np.load(f) for f in files.values())
    assert json.loads(str(second["metadata"]))["seed"] == DEMO_SEED
    for key in ("obs", "actions", "episode_seed"):
        assert np.array_equal(first[key], second[key])


def test_batch_size_sets_the_rows_of_each_gradient_step(tmp_path, monkeypatch):
    """--batch-size N: every gradient step sees N rows, the last N / 2 of them cloning rows, and
    the run's config.json keeps N (so --resume and scape-report see it)."""
    out = tmp_path / "run"
    seen = []
    from scape.learner.ddpg_bc import DDPGBC

    update = DDPGBC.update

    def recording(self, o, g, o2, u, r, n_bc=0, q_filter=True):
        seen.append((len(o), n_bc))
        return update(self, o, g, o2, u, r, n_bc, q_filter)

    monkeypatch.setattr(DDPGBC, "update", recording)
    assert train_cli.main(SMALL + ["--method", "il", "--epochs", "1", "--batch-size", "64",
                                   "--demos", str(tmp_path / "d.npz"), "--out", str(out)]) == 0
    assert seen and set(seen) == {(64, 32)}
    assert json.loads((out / "config.json").read_text())["train"]["batch_size"] == 64


def test_save_every_keeps_the_policy_of_a_shorter_run(tmp_path):
    """policy_epochE.pt of a long run is the final policy of a run of E epochs: what lets one
    run measure several budgets (docs/learner.md, --save-every)."""
    demos = tmp_path / "demos.npz"
    args = ["--env", "toy", "--cycles", "3", "--batches", "5", "--test-episodes", "2",
            "--no-progress", "--threads", "1", "--no-compile", "--demos", str(demos)]
    assert train_cli.main(args + ["--epochs", "3", "--save-every", "2", "--out", str(tmp_path / "long")]) == 0
    assert train_cli.main(args + ["--epochs", "2", "--out", str(tmp_path / "short")]) == 0
    kept = sorted(p.name for p in (tmp_path / "long").glob("policy_epoch*.pt"))
    assert kept == ["policy_epoch2.pt"]
    a = torch.jit.load(str(tmp_path / "long" / "policy_epoch2.pt")).state_dict()
    b = torch.jit.load(str(tmp_path / "short" / "policy.pt")).state_dict()
    c = torch.jit.load(str(tmp_path / "long" / "policy.pt")).state_dict()
    assert a.keys() == b.keys()
    for name, tensor in a.items():
        torch.testing.assert_close(b[name], tensor, rtol=0, atol=0)
    assert any(not torch.equal(c[name], tensor) for name, tensor in a.items())   # epoch 3 moved on


def test_averaging_does_not_change_training(tmp_path):
    """The last actor of a run with --policy-average F is, bit for bit, the export of the same run
    with --policy-average 0: the average only changes which weights policy.pt carries."""
    demos = tmp_path / "demos.npz"
    args = ["--env", "toy", "--cycles", "3", "--batches", "5", "--test-episodes", "2",
            "--no-progress", "--threads", "1", "--no-compile", "--demos", str(demos), "--epochs", "3"]
    assert train_cli.main(args + ["--policy-average", "0.5", "--out", str(tmp_path / "avg")]) == 0
    assert train_cli.main(args + ["--policy-average", "0", "--out", str(tmp_path / "last")]) == 0
    latest = torch.jit.load(str(tmp_path / "avg" / "policy_latest.pt")).state_dict()
    last = torch.jit.load(str(tmp_path / "last" / "policy.pt")).state_dict()
    assert latest.keys() == last.keys()
    for name, tensor in last.items():
        torch.testing.assert_close(latest[name], tensor, rtol=0, atol=0)


def test_policy_average_exports_the_mean_of_the_last_actors_and_survives_resume(tmp_path):
    """--policy-average 0.5 over 4 epochs: policy.pt carries the mean of the actors of epochs 3
    and 4 (kept by --save-every 1), policy_latest.pt the actor of epoch 4; a run stopped after
    epoch 3 and resumed exports the same average."""
    demos = tmp_path / "demos.npz"
    args = ["--env", "toy", "--cycles", "3", "--batches", "5", "--test-episodes", "2",
            "--no-progress", "--threads", "1", "--no-compile", "--demos", str(demos),
            "--policy-average", "0.5", "--save-every", "1"]
    run = tmp_path / "run"
    assert train_cli.main(args + ["--epochs", "4", "--out", str(run)]) == 0
    sd = {name: torch.jit.load(str(run / name)).state_dict()
          for name in ("policy.pt", "policy_latest.pt", "policy_epoch3.pt", "policy_epoch4.pt")}
    bodies = [k for k in sd["policy.pt"] if k.startswith("body.")]
    for k in bodies:
        torch.testing.assert_close(sd["policy.pt"][k], (sd["policy_epoch3.pt"][k] + sd["policy_epoch4.pt"][k]) / 2)
        torch.testing.assert_close(sd["policy_latest.pt"][k], sd["policy_epoch4.pt"][k], rtol=0, atol=0)
    assert not torch.equal(sd["policy_epoch3.pt"][bodies[0]], sd["policy_epoch4.pt"][bodies[0]])
    for k in ("o_mean", "o_std"):   # the normaliser: the latest statistics
        torch.testing.assert_close(sd["policy.pt"][k], sd["policy_latest.pt"][k], rtol=0, atol=0)

    class Killed(Exception):
        pass

    class KilledAfterEpoch3(Trainer):
        def save_checkpoint(self) -> None:
            super().save_checkpoint()
            if self.epoch == 3:
                raise Killed

    killed = tmp_path / "killed"
    cfg = TrainConfig(**resolve_train_config(dict(
        env="toy", method="scape", epochs=4, cycles=3, batches=5, test_episodes=2,
        demos=str(demos), threads=1, policy_average=0.5, save_every=1)))
    with pytest.raises(Killed):
        KilledAfterEpoch3(killed, cfg, progress=False).train()
    assert train_cli.main(["--out", str(killed), "--resume", "--no-progress"]) == 0
    resumed = torch.jit.load(str(killed / "policy.pt")).state_dict()
    for k in bodies:
        torch.testing.assert_close(resumed[k], sd["policy.pt"][k], rtol=0, atol=0)


def test_stiffness_noise_explores_the_stiffness_entries_only(tmp_path, monkeypatch):
    """--stiffness-noise S: exploration draws the stiffness entries [a_k, a_klim] with std S and
    the pose entry with the method's 0.1; the evaluation episodes stay noiseless."""
    from scape.learner.ddpg_bc import DDPGBC

    act, seen = DDPGBC.act, []

    def recording(self, o, g, rng, noise_eps=0.0, random_eps=0.0, random_last=0):
        seen.append(np.array(noise_eps, dtype=float))
        return act(self, o, g, rng, noise_eps, random_eps, random_last)

    monkeypatch.setattr(DDPGBC, "act", recording)
    assert train_cli.main(SMALL + ["--epochs", "1", "--stiffness-noise", "0.5",
                                   "--demos", str(tmp_path / "d.npz"),
                                   "--out", str(tmp_path / "run")]) == 0
    explored = [s for s in seen if np.any(s > 0)]
    assert explored and all(np.allclose(s, [0.1, 0.5, 0.5]) for s in explored)
    assert any(np.all(s == 0) for s in seen)                     # the test episodes


@pytest.mark.parametrize("given,expected", [([], 0.1), (["--random-eps", "0"], 0.0),
                                            (["--random-eps", "0.25"], 0.25)])
def test_random_eps_sets_the_share_of_random_actions(tmp_path, monkeypatch, given, expected):
    """--random-eps E: the exploration takes a random action with probability E (default the
    paper's 0.1 for a stage that clones demonstrations); the test episodes take none."""
    from scape.learner.ddpg_bc import DDPGBC

    act, seen = DDPGBC.act, []

    def recording(self, o, g, rng, noise_eps=0.0, random_eps=0.0, random_last=0):
        if np.any(np.asarray(noise_eps) > 0):
            seen.append(random_eps)
        return act(self, o, g, rng, noise_eps, random_eps, random_last)

    monkeypatch.setattr(DDPGBC, "act", recording)
    assert train_cli.main(SMALL + ["--epochs", "1", *given, "--demos", str(tmp_path / "d.npz"),
                                   "--out", str(tmp_path / "run")]) == 0
    assert seen and set(seen) == {expected}


def test_demo_uncertainties_record_the_demonstrations_in_the_perturbed_env(tmp_path, monkeypatch):
    """--demo-uncertainties: the run's own demonstration file is named for it and recorded with
    every uncertainty of the env on; without it the file is the clean one."""
    from scape.demos.schema import read_demo_metadata
    from scape.learner.trainer import demo_path

    monkeypatch.chdir(tmp_path)
    for flag, suffix, recorded in (("--demo-uncertainties", "_unc", True),
                                   ("--no-demo-uncertainties", "", False)):
        assert train_cli.main(SMALL + ["--epochs", "1", flag, "--out", str(tmp_path / flag)]) == 0
        cfg = TrainConfig.of_run(tmp_path / flag)
        assert cfg.demo_uncertainties is recorded
        path = demo_path(cfg)
        assert path.name == f"toy_position_found_n100{suffix}.npz" and path.is_file()
        assert set(read_demo_metadata(path)["uncertainties"].values()) == {recorded}
