"""Exploration workers (--workers N) and the imitation regulator's decision rule."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch

from learner_toy_env import T_TOY, register_toy
from scape.cli import train as train_cli
from scape.learner.ddpg_bc import AgentConfig, DDPGBC
from scape.learner.export import load_policy
from scape.learner.regulator import ImitationRegulator
from scape.learner.trainer import TrainConfig, Trainer

register_toy()

SMALL = dict(env="toy", method="scape", cycles=3, batches=4, test_episodes=2, threads=1,
             hidden=32)


def _rows(run):
    with open(run / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


# -- the regulator ---------------------------------------------------------------------------
def _decisions(rule: str, evaluations: list[tuple[int, int]], sr_ref: float = 0.65) -> list[bool]:
    reg = ImitationRegulator(sr_ref, rule)
    out = []
    for successes, episodes in evaluations:
        reg.record(successes, episodes)
        out.append(reg.reached())
    return out


LUCKY_THEN_LOW = [(9, 10), (2, 10), (0, 10), (3, 10), (1, 10)]


def test_one_lucky_evaluation_does_not_switch_the_regulator():
    assert not any(_decisions("wilson", LUCKY_THEN_LOW))
    assert _decisions("latest", LUCKY_THEN_LOW)[0]          # the authors' rule switches on it
    assert not any(_decisions("wilson", [(10, 10), (0, 10), (0, 10), (1, 10)]))


def test_sustained_success_switches_the_regulator():
    assert _decisions("wilson", [(3, 10), (9, 10), (9, 10), (10, 10)]) == [False, False, False, True]
    # the bound: 25 of 30 pooled (Wilson 95 % lower bound 0.664) switches, 24 (0.627) does not
    assert _decisions("wilson", [(5, 10), (10, 10), (10, 10)])[-1]
    assert not _decisions("wilson", [(4, 10), (10, 10), (10, 10)])[-1]
    # 8 workers' 80 test episodes: one convincing evaluation is enough, a marginal one is not
    assert _decisions("wilson", [(61, 80)]) == [True]
    assert _decisions("wilson", [(60, 80)]) == [False]


def test_the_trainer_decides_with_the_rule_and_logs_the_evidence(tmp_path):
    demos = str(tmp_path / "demos.npz")
    tr = Trainer(tmp_path / "run", TrainConfig(**SMALL, epochs=1, demos=demos), progress=False)
    tr._setup_stage()
    tr.buffer.store({"observation": tr.demo_buffer.obs[0], "achieved_goal": tr.demo_buffer.ag[0],
                     "desired_goal": tr.demo_buffer.g[0], "action": tr.demo_buffer.u[0],
                     "info": {k: v[0] for k, v in tr.demo_buffer.info.items()}})
    tr.regulator.record(9, 10)
    assert tr._cloning_source() is tr.demo_buffer and tr.regulator_source == "demo"
    for _ in range(2):
        tr.regulator.record(10, 10)
    assert tr._cloning_source() is tr.buffer and tr.regulator_source == "replay"
    tr.regulator.record(0, 10)                                   # irreversible
    assert tr._cloning_source() is tr.buffer
    assert "29/30" in (tmp_path / "run" / "events.log").read_text()


# -- the gradient of N workers ----------------------------------------------------------------
def _worker_batch(seed: int, n: int = 48):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(n, 3, generator=g), torch.randn(n, 1, generator=g),
            torch.randn(n, 3, generator=g), torch.rand(n, 2, generator=g) * 2 - 1,
            -torch.rand(n, generator=g)]


def test_one_step_on_two_workers_batches_is_the_average_of_their_gradients():
    n, n_bc = 48, 16

    def agent(workers: int) -> DDPGBC:
        torch.manual_seed(0)
        a = DDPGBC(AgentConfig(obs_dim=3, goal_dim=1, action_dim=2, T=20, hidden=32,
                               q_weight=0.001, workers=workers))
        a.o_norm.update(np.random.default_rng(0).normal(size=(100, 3)))
        a.g_norm.update(np.random.default_rng(1).normal(size=(100, 1)))
        return a

    a, b = _worker_batch(1, n), _worker_batch(2, n)
    one = agent(1)
    ga, gb = one.gradients(*a, n_bc), one.gradients(*b, n_bc)
    # joined as the trainer joins them: both replay parts, then both cloning parts
    joined = [torch.cat([x[: n - n_bc], y[: n - n_bc], x[n - n_bc:], y[n - n_bc:]])
              for x, y in zip(a, b)]
    gj = agent(2).gradients(*joined, 2 * n_bc)
    for which in (0, 1):                                          # critic, actor
        for pa, pb, pj in zip(ga[which], gb[which], gj[which]):
            torch.testing.assert_close(pj, (pa + pb) / 2, rtol=1e-4, atol=1e-6)


def test_workers_collect_the_same_episodes_on_any_number_of_threads():
    from learner_toy_env import make_toy
    from scape.learner.workers import Workers, worker_rngs

    def collect(threads):
        envs = [make_toy("stiffness") for _ in range(3)]
        workers = Workers(envs, worker_rngs(5, np.random.default_rng(5), 3), threads)
        policy = lambda o, g, rng: rng.uniform(-1.0, 1.0, 3).astype(np.float32)  # noqa: E731
        episodes = workers.run(policy, T_TOY, None, 2)
        workers.close()
        return episodes, workers.threads

    (one, n1), (three, n3) = collect(1), collect(3)
    assert (n1, n3) == (1, 3)
    assert len(one) == len(three) == 3 * 2
    for (a, ma), (b, mb) in zip(one, three):
        np.testing.assert_array_equal(a["action"], b["action"])
        np.testing.assert_array_equal(a["observation"], b["observation"])
        np.testing.assert_equal(ma, mb)   # NaN (e.g. no step in free motion) equals NaN


# -- training with workers ----------------------------------------------------------------------
def test_two_workers_collect_twice_the_experience_and_export(tmp_path):
    cfg = TrainConfig(**SMALL, epochs=2, workers=2, demos=str(tmp_path / "demos.npz"))
    Trainer(tmp_path / "run", cfg, progress=False).train()
    state = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=True)
    assert state["buffer"]["size"] == 2 * 2 * 3                  # epochs x workers x cycles
    assert len(state["regulator_history"]) == 2
    assert all(n == 2 * 2 for _, n in state["regulator_history"])  # workers x test episodes
    assert int(_rows(tmp_path / "run")[-1]["env_steps"]) == 2 * 3 * T_TOY   # per worker
    assert json.loads((tmp_path / "run" / "config.json").read_text())["train"]["workers"] == 2
    policy, meta = load_policy(tmp_path / "run" / "policy.pt")
    assert policy(torch.zeros(meta["obs_dim"]), torch.zeros(meta["goal_dim"])).shape == (3,)
    # the workers' episodes differ (own seed streams), and threads do not change the result
    assert not np.array_equal(state["buffer"]["obs"][0].numpy(), state["buffer"]["obs"][1].numpy())
    Trainer(tmp_path / "again", cfg, progress=False).train()
    again = torch.load(tmp_path / "again" / "checkpoint.pt", weights_only=True)
    for name, tensor in state["agent"]["actor"].items():
        torch.testing.assert_close(again["agent"]["actor"][name], tensor, rtol=0, atol=0)


def test_resume_with_two_workers_continues_exactly(tmp_path):
    demos = str(tmp_path / "demos.npz")
    straight = TrainConfig(**SMALL, epochs=3, workers=2, demos=demos)
    Trainer(tmp_path / "straight", straight, progress=False).train()
    killed = TrainConfig(**SMALL, epochs=2, workers=2, demos=demos)
    Trainer(tmp_path / "killed", killed, progress=False).train()
    conf = json.loads((tmp_path / "killed" / "config.json").read_text())
    conf["train"]["epochs"] = 3
    (tmp_path / "killed" / "config.json").write_text(json.dumps(conf))
    assert train_cli.main(["--out", str(tmp_path / "killed"), "--resume", "--no-progress"]) == 0
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "killed" / "checkpoint.pt", weights_only=True)
    for key in ("actor", "critic"):
        for name, tensor in a["agent"][key].items():
            torch.testing.assert_close(b["agent"][key][name], tensor, rtol=0, atol=0)
    assert a["regulator_history"] == b["regulator_history"]
    assert [r["eval_overall_success"] for r in _rows(tmp_path / "straight")] == \
        [r["eval_overall_success"] for r in _rows(tmp_path / "killed")]


# -- user mistakes --------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["0", "-2"])
def test_bad_worker_counts_are_refused(tmp_path, capsys, value):
    assert train_cli.main(["--env", "toy", "--workers", value, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "argument --workers: must be at least 1" in err
    assert not (tmp_path / "r").exists()


def test_resume_with_other_workers_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    from dataclasses import asdict
    (run / "config.json").write_text(json.dumps({"train": asdict(TrainConfig(env="toy", workers=2))}))
    assert train_cli.main(["--out", str(run), "--resume", "--workers", "4"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--workers 4 differs from the run" in err
