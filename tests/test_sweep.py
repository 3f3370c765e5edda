"""scape-sweep: bad input, the state of a trial on disk, the loopback-only namespace, and a tiny
sweep through Ray that is interrupted and resumed (CI)."""
from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from learner_toy_env import register_toy
from scape.cli import sweep as sweep_cli
from scape.learner.trainer import TrainConfig, Trainer
from scape.run_dir import read_metrics
from scape.sweep.trials import Trial, trial_command, trial_state

register_toy()
SCRIPTS = Path(sys.executable).parent


def _error(capsys, argv) -> str:
    assert sweep_cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("scape-sweep: error: "), err
    return err


@pytest.mark.parametrize("argv,needle", [
    (["--envs", "bogus", "--methods", "scape", "--seeds", "0"], "unknown env 'bogus'"),
    (["--envs", "toy", "--methods", "nosuch", "--seeds", "0"], "unknown method 'nosuch'"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "-1"], "argument --seeds: a seed must be"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--", "--cycles", "0"],
     "options after --: argument --cycles: must be at least 1"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "1", "1"], "--seeds lists a value twice"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--workers", "0"], "--workers"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--steps", "-5"], "--steps"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--eval-episodes", "0"],
     "--eval-episodes"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--", "--seed", "3"],
     "--seed after -- is set by scape-sweep"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--", "--bogus"],
     "scape-train does not know --bogus"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--address", "127.0.0.1:1",
      "--netns"], "--address joins an existing cluster"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--variants", "no colon"],
     "argument --variants: takes NAME:OPTIONS"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--variants", "a:", "a:--paper"],
     "--variants lists a value twice"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--variants", "a:--bogus 1"],
     "--variants a: scape-train does not know --bogus"),
    (["--envs", "toy", "--methods", "scape", "--seeds", "0", "--variants", "a:--seed 4"],
     "--seed in --variants a is set by scape-sweep"),
    (["--envs", "block", "--methods", "scape", "--seeds", "0", "--variants",
      "a:--env-kwargs kick_axis=z"], "kick_axis must be one of"),
    (["--envs", "block", "--methods", "scape", "--seeds", "0", "--variants",
      "a:--env-kwargs bogus=1"], "--env-kwargs bogus: not an option of env 'block'"),
    (["--envs", "toy", "--methods", "scape", "position", "--seeds", "0", "--variants",
      "held:--demo-stiffness 0.4"], "toy/held/position_s0 (--variants held): --demo-stiffness"),
])
def test_bad_input_gives_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    err = _error(capsys, ["--out", str(tmp_path / "runs")] + argv)
    assert needle in err
    assert not (tmp_path / "runs").exists()


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    out = tmp_path / "runs"
    out.write_text("not a folder")
    err = _error(capsys, ["--envs", "toy", "--methods", "scape", "--seeds", "0", "--out", str(out)])
    assert "is a file" in err


def test_unreachable_address_is_one_line(tmp_path, capsys):
    with socket.socket() as s:          # a loopback port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    err = _error(capsys, ["--envs", "toy", "--methods", "rl", "--seeds", "0",
                          "--out", str(tmp_path / "runs"), "--address", f"127.0.0.1:{port}"])
    assert f"--address 127.0.0.1:{port}: no Ray cluster reachable" in err


def _toy_run(run: Path, epochs: int) -> None:
    cfg = TrainConfig(env="toy", method="rl", epochs=epochs, cycles=2, batches=2, test_episodes=2,
                      hidden=16, threads=1)
    Trainer(run, cfg, progress=False).train()


def test_trial_state_new_partial_done(tmp_path):
    from scape.cli import evaluate as eval_cli

    trial = Trial("toy", "rl", 0)
    run = trial.run_dir(tmp_path)
    assert trial_state(run).state == "new"
    assert "--resume" not in trial_command(trial, tmp_path, tmp_path, 1, [], 5).train
    _toy_run(run, 1)
    conf = json.loads((run / "config.json").read_text())
    conf["train"]["epochs"] = 2                    # as a run stopped after epoch 1 of 2
    (run / "config.json").write_text(json.dumps(conf))
    state = trial_state(run)
    assert (state.state, state.epoch, state.epochs) == ("partial", 1, 2)
    command = trial_command(trial, tmp_path, tmp_path, 8, ["--steps", "9"], 5)
    assert command.train[-4:] == ["--out", str(run.resolve()), "--resume", "--no-progress"]
    assert "--steps" not in command.train and "--workers" not in command.train  # from the run
    from scape.cli import train as train_cli
    assert train_cli.main(["--out", str(run), "--resume", "--no-progress"]) == 0
    assert trial_state(run).state == "partial"     # trained, not evaluated
    assert eval_cli.main(["--policy", str(run / "policy.pt"), "--env", "toy", "--episodes", "3",
                          "--json", str(run / "eval.json")]) == 0
    state = trial_state(run)
    assert state.state == "done" and state.evaluated.count("[") == 1
    # an evaluation of an earlier policy does not count once the run has trained further
    conf["train"]["epochs"] = 3
    (run / "config.json").write_text(json.dumps(conf))
    assert train_cli.main(["--out", str(run), "--resume", "--no-progress"]) == 0
    assert trial_state(run).state == "partial"


def test_a_variant_has_its_run_directory_its_options_and_its_demonstrations(tmp_path):
    from scape.cli.sweep import trial_config
    from scape.sweep.trials import grid, parse_variant

    def command_of(trial, options):
        return trial_command(trial, tmp_path, tmp_path / "demos", 1, options, 5,
                             trial_config(trial, tuple(options)))

    held = parse_variant("held:--demo-stiffness 0.4 --regulator never")
    trials = grid(["toy"], ["scape", "rl"], [0], [parse_variant("paper:"), held])
    assert [t.name for t in trials] == ["toy/paper/scape_s0", "toy/paper/rl_s0",
                                        "toy/held/scape_s0", "toy/held/rl_s0"]
    command = command_of(trials[2], ["--cycles", "2"])
    assert command.run_dir == str((tmp_path / "toy" / "held" / "scape_s0").resolve())
    train = command.train
    assert train[train.index("--demos") + 1] == str((tmp_path / "demos" / "toy_held_k0.4_n100_unc.npz").resolve())
    assert train[train.index("--cycles"):train.index("--cycles") + 6] == [
        "--cycles", "2", "--demo-stiffness", "0.4", "--regulator", "never"]
    paper = command_of(trials[0], []).train
    assert paper[paper.index("--demos") + 1].endswith("toy_paper_found_n100_unc.npz")  # the default's
    more = command_of(trials[0], ["--n-demos", "50"]).train
    assert more[more.index("--demos") + 1].endswith("toy_paper_found_n50_unc.npz")   # never the 100-file
    clean = command_of(trials[0], ["--no-demo-uncertainties"]).train
    uncertain = command_of(trials[0], ["--demo-uncertainties"]).train
    assert clean[clean.index("--demos") + 1].endswith("toy_paper_found_n100.npz")
    assert uncertain[uncertain.index("--demos") + 1].endswith("toy_paper_found_n100_unc.npz")


def test_workers_reach_the_trainer_only_when_not_one(tmp_path):
    trial = Trial("toy", "rl", 0)
    assert "--workers" not in trial_command(trial, tmp_path, tmp_path, 1, [], 5).train
    train = trial_command(trial, tmp_path, tmp_path, 4, [], 5).train
    assert train[train.index("--workers") + 1] == "4"


def test_workers_need_a_trainer_that_has_them(tmp_path, capsys):
    from scape.cli.train import _parser as train_parser

    argv = ["--out", str(tmp_path / "runs"), "--envs", "bogus", "--methods", "scape",
            "--seeds", "0", "--workers", "8"]
    err = _error(capsys, argv)
    if train_parser().parse_known_args(["--workers", "8"])[1]:     # scape-train without --workers
        assert "--workers 8: this scape-train has no --workers option" in err
    else:                                                          # then the env is the problem
        assert "unknown env 'bogus'" in err


# -- the loopback-only network namespace ---------------------------------------------------------

def _in_loopback_namespace(check: str) -> subprocess.CompletedProcess:
    """Runs the Python code ``check`` in a new loopback-only namespace."""
    code = ("import sys\nfrom scape.sweep import netns\n"
            "netns.exec_in_loopback_namespace([sys.executable, '-c', sys.argv[1]])\n")
    return subprocess.run([sys.executable, "-c", code, check], cwd="/", capture_output=True,
                          text=True, timeout=120)


def _can_make_namespaces() -> bool:
    return _in_loopback_namespace("").returncode == 0


@pytest.fixture(scope="module")
def loopback_sweep():
    """Runs ``scape-sweep --netns ARGS`` (Ray inside a namespace with only lo); skips where this
    kernel or user may not create network namespaces."""
    if not _can_make_namespaces():
        pytest.skip("cannot create a network namespace here (needs root or user namespaces)")

    def start(args: list[str], cwd: Path) -> subprocess.Popen:
        return subprocess.Popen([str(SCRIPTS / "scape-sweep"), "--netns", *args], cwd=cwd,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return start


def test_listening_addresses_tell_loopback_from_the_rest(loopback_sweep):
    code = """
import socket
from scape.sweep import netns
assert netns.interfaces() == ["lo"], netns.interfaces()
a = socket.socket(); a.bind(("127.0.0.1", 0)); a.listen()
b = socket.socket(); b.bind(("0.0.0.0", 0)); b.listen()
listening = netns.listening_addresses()
assert f"127.0.0.1:{a.getsockname()[1]}" in listening, listening
assert netns.non_loopback_listeners() == [f"0.0.0.0:{b.getsockname()[1]}"], listening
"""
    out = _in_loopback_namespace(code)
    assert out.returncode == 0, out.stderr[-2000:]


TINY = ["--envs", "nufingers", "--methods", "position", "--epochs", "2", "--eval-episodes", "2",
        "--cpus", "2"]
TINY_TRAIN = ["--", "--cycles", "1", "--batches", "2", "--test-episodes", "1", "--no-compile",
              "--threads", "1"]


def _finish(proc: subprocess.Popen, timeout: float = 240) -> tuple[int, str]:
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


@pytest.mark.parametrize("delay", [1.0, 2.0, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 7.0])
def test_ctrl_c_while_ray_starts_is_one_line_and_130(tmp_path, loopback_sweep, delay):
    """Ctrl-C at times spread over Ray's start-up, from the sweep's first line (printed before
    Ray loads) to its trials running: exit 130 and one line, never a crash. (On the 2-core
    machine, busy, a KeyboardInterrupt raised inside ray.init crashed the interpreter with
    SIGSEGV in 5 of 8 tries 4.0-4.8 s after that line.)"""
    proc = loopback_sweep(TINY[:4] + ["--epochs", "400"] + TINY[6:] + ["--seeds", "0",
                                                                     "--out", str(tmp_path)]
                          + TINY_TRAIN, tmp_path)
    first = proc.stdout.readline()
    assert first.startswith("sweep: "), first + proc.communicate()[0][-3000:]
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    rc, log = _finish(proc)
    # the sweep's own line (stderr), beside the trials' progress lines (stdout)
    said = [line for line in log.splitlines()
            if line.startswith(("scape-sweep:", "sweep interrupted"))]
    assert rc == 130 and "Traceback" not in log and "Segmentation" not in log, log[-3000:]
    assert len(said) == 1 and "interrupted" in said[0], log[-3000:]


def test_tiny_sweep_on_ray_skips_done_and_resumes_interrupted(tmp_path, loopback_sweep):
    """CI's sweep: 2 trials through Ray on loopback; one done, one interrupted then resumed."""
    pytest.importorskip("scape.tasks.nufingers.env")
    out = tmp_path / "runs"
    done, cut = out / "nufingers" / "position_s0", out / "nufingers" / "position_s1"
    # started from a source checkout: its uncompiled package must not reach Ray's workers
    checkout = tmp_path / "checkout"
    (checkout / "scape").mkdir(parents=True)
    (checkout / "scape" / "__init__.py").write_text("raise ImportError('the source tree')\n")
    rc, log = _finish(loopback_sweep(TINY + ["--seeds", "0", "--out", "../runs"] + TINY_TRAIN,
                                     checkout))
    assert rc == 0, log[-3000:]
    assert "node ip 127.0.0.1," in log and "every listening socket is on loopback" in log, log
    assert len(read_metrics(done)) == 2
    result = json.loads((done / "eval.json").read_text())
    assert result["episodes"] == 2 and result["env_steps"] == 2 * 75
    assert "overall  success" in (done / "eval.txt").read_text()
    done_files = {p.name: p.stat().st_mtime_ns for p in done.iterdir()}

    # seed 1 with many epochs, interrupted (SIGINT, as Ctrl-C) once its first checkpoint is written
    proc = loopback_sweep(TINY[:4] + ["--epochs", "400"] + TINY[6:] + ["--seeds", "0", "1",
                                                                     "--out", str(out)] + TINY_TRAIN,
                          tmp_path)
    deadline = time.monotonic() + 200
    while not (cut / "checkpoint.pt").is_file():       # written after the epoch's metrics row
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()[0][-3000:]
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    rc, log = _finish(proc)
    assert rc == 130, log[-3000:]
    assert "1 resumed" not in log and "1 done already" in log
    rows = read_metrics(cut)
    kept = int(torch.load(cut / "checkpoint.pt", weights_only=True)["epoch"])
    # the epoch in progress at the interrupt may have its row but not yet its checkpoint
    assert 1 <= kept < 400 and len(rows) in (kept, kept + 1) and not (cut / "eval.json").exists()
    assert "scape-train: interrupted" in (cut / "train.log").read_text()
    assert not [line for line in subprocess.run(["ps", "-eo", "args"], capture_output=True,
                                                text=True).stdout.splitlines()
                if str(cut) in line and "scape.cli.train" in line]     # no trainer left behind

    # one more epoch for the interrupted run (its stored budget), then the same sweep again
    conf = json.loads((cut / "config.json").read_text())
    conf["train"]["epochs"] = kept + 1
    (cut / "config.json").write_text(json.dumps(conf))
    rc, log = _finish(loopback_sweep(TINY + ["--seeds", "0", "1", "--out", str(out)] + TINY_TRAIN,
                                     tmp_path))
    assert rc == 0, log[-3000:]
    assert "1 to run (1 resumed), 1 done already" in log
    assert {p.name: p.stat().st_mtime_ns for p in done.iterdir()} == done_files   # skipped
    resumed = read_metrics(cut)
    assert [int(r["epoch"]) for r in resumed] == list(range(1, kept + 2))
    assert resumed[:kept] == rows[:kept]                   # continued, not restarted
    assert json.loads((cut / "eval.json").read_text())["env_steps"] == (kept + 1) * 75
    assert "position_s1" in log and "final overall" in log

    from scape.cli import report as report_cli
    assert report_cli.main([str(out), "--out", str(tmp_path / "report"), "--no-plots"]) == 0
    table = (tmp_path / "report" / "table.md").read_text().splitlines()
    assert len(table) == 4 and all(line.startswith("| position") for line in table[2:])
