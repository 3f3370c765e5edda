"""scape-transfer: policies through scape-deploy's path (C++ loop, CAN frames on the loopback bus, the
C++ robot stand-in) with fresh objects and robot dynamics per episode, beside the simulation."""
import json

import pytest

from scape.cli.transfer import main

torch = pytest.importorskip("torch")


class Rotate(torch.nn.Module):  # (no postponed annotations in this file: TorchScript reads them)
    """scape-deploy's scripted rotate policy as an exported TorchScript policy."""
    metadata_json: str

    def __init__(self):
        super().__init__()
        self.metadata_json = json.dumps({"env_id": "scape/NuFingers-v0", "env": "nufingers", "control": "stiffness",
                                         "method": "scripted:rotate", "obs_dim": 15, "action_dim": 4, "k_max": 1.0})

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        error = observation[:, 6]
        squeeze = torch.minimum(-10.0 * observation[:, 7], -10.0 * observation[:, 8])
        a_l = torch.where(squeeze < 0.8, torch.full_like(error, -0.3),
                          torch.where(squeeze > 1.6, torch.full_like(error, 0.2), torch.zeros_like(error)))
        a_t = torch.where(squeeze >= 0.5, torch.clamp(3.0 * error, -1.0, 1.0), torch.zeros_like(error))
        ones = torch.ones_like(error)
        return torch.stack([a_l, a_t, ones, ones], dim=1) + 0.0 * desired_goal


class RotatePosition(torch.nn.Module):
    """The same rotate rule as a position-control policy: 13 observations, actions [a_l, a_theta]
    (the stiffness version's a_k = a_klim = 1 keep k at k_max, which position control does)."""
    metadata_json: str

    def __init__(self):
        super().__init__()
        self.metadata_json = json.dumps({"env_id": "scape/NuFingers-v0", "env": "nufingers", "control": "position",
                                         "method": "scripted:rotate", "obs_dim": 13, "action_dim": 2, "k_max": 1.0})
        self.rotate = Rotate()

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        padded = torch.cat([observation, torch.ones_like(observation[:, :2])], dim=1)
        return self.rotate(padded, desired_goal)[:, :2]


@pytest.fixture(scope="module")
def rotate_policy(tmp_path_factory):
    path = tmp_path_factory.mktemp("policy") / "policy.pt"
    torch.jit.save(torch.jit.script(Rotate()), str(path))
    return str(path)


def transfer(tmp_path, *args):
    out = tmp_path / "transfer.json"
    rc = main([*args, "--json", str(out)])
    return rc, json.loads(out.read_text())


def test_a_good_policy_reaches_its_goals_on_the_emulated_robot(tmp_path, rotate_policy, capsys):
    rc, result = transfer(tmp_path, "--policy", rotate_policy, "--episodes", "3", "--sim-episodes", "1")
    assert rc == 0
    robot = result["summary"]["robot"]
    assert robot["overall_success"][0] == 1.0, result["episodes"]
    assert robot["force_peak_max"] < 4.5 and robot["faults"] == 0
    goals = {round(e["goal"], 6) for e in result["episodes"]}
    widths = {round(e["object_half_width"], 6) for e in result["episodes"]}
    latencies = {round(e["dynamics"]["latency"], 6) for e in result["episodes"]}
    assert len(goals) == len(widths) == len(latencies) == 3  # a fresh object, goal and robot each episode
    assert all(0.015 <= w <= 0.025 for w in widths) and all(0.001 <= t <= 0.003 for t in latencies)
    assert all(abs(e["phi"] - e["goal"]) < 0.19635 for e in result["episodes"])
    assert result["summary"]["sim"]["episodes"] == 1
    out = capsys.readouterr().out
    assert "robot" in out and "simulation" in out and "95% CI" in out


def test_a_too_stiff_policy_shows_up_as_unsafe(tmp_path):
    rc, result = transfer(tmp_path, "--policy", "scripted:stiff", "--episodes", "2", "--sim-episodes", "0")
    assert rc == 0
    robot = result["summary"]["robot"]
    assert robot["safe"][0] == 0.0 and robot["overall_success"][0] == 0.0
    assert all(e["force_peak"] > 4.5 for e in result["episodes"])


def test_the_robot_dynamics_reach_the_robot(tmp_path, rotate_policy):
    """Motors too weak to squeeze (torque limit 2 mN m): the good policy no longer grips or turns."""
    rc, result = transfer(tmp_path, "--policy", rotate_policy, "--episodes", "1", "--sim-episodes", "0",
                          "--torque-limit", "0.002")
    assert rc == 0
    (episode,) = result["episodes"]
    assert episode["dynamics"]["torque_limit"] == 0.002
    assert not episode["task_success"] and episode["force_peak"] < 0.5


def test_a_seed_gives_the_same_episode(tmp_path, rotate_policy):
    runs = [transfer(tmp_path, "--policy", rotate_policy, "--episodes", "1", "--sim-episodes", "0", "--seed", "7")[1]
            for _ in range(2)]
    assert runs[0]["episodes"][0]["phi"] == runs[1]["episodes"][0]["phi"]


@pytest.mark.parametrize("args, words", [
    (["--latency", "0.003:0.001"], "--latency"),
    (["--friction", "nan"], "--friction"),
    (["--episodes", "0"], "--episodes"),
    (["--rate", "2000"], "--rate"),
    (["--bus", "nocan7"], "nocan7"),
])
def test_bad_input_is_one_line_and_exit_2(rotate_policy, capsys, args, words):
    rc = main(["--policy", rotate_policy, *args])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert words in err


def test_a_text_file_is_not_a_policy(tmp_path, capsys):
    path = tmp_path / "policy.txt"
    path.write_text("not a policy\n")
    assert main(["--policy", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not a TorchScript file" in err


def test_scape_report_builds_the_transfer_table_from_the_runs_json(tmp_path, rotate_policy):
    """docs/transfer.md's table is scape-report's: the row carries what scape-transfer measured."""
    from scape.cli import report as report_cli

    run = tmp_path / "runs" / "nufingers" / "scripted_s0"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"train": {"env": "nufingers", "method": "scripted",
                                                           "seed": 0}}))
    assert main(["--policy", rotate_policy, "--episodes", "2", "--sim-episodes", "1",
                 "--json", str(run / "transfer.json")]) == 0
    page = tmp_path / "transfer.md"
    page.write_text("before\n<!-- scape-report: transfer -->\nold\n<!-- /scape-report: transfer -->\nafter\n")
    assert report_cli.main([str(tmp_path / "runs"), "--transfer", "--out", str(tmp_path / "out"),
                            "--into", str(page)]) == 0
    text = page.read_text()
    assert "old" not in text and text.startswith("before") and text.endswith("after\n")
    row = [line for line in text.splitlines() if line.startswith("| scripted |")]
    assert len(row) == 1 and "1.00 [0.34, 1.00] (n 2)" in row[0]   # 2 of 2 goals on the robot
    assert (tmp_path / "out" / "transfer.md").read_text() in text
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report_cli.main([str(empty), "--transfer", "--out", str(tmp_path / "o2")]) == 2


def test_a_position_control_policy_runs_with_its_own_observation(tmp_path, rotate_policy):
    """13 observations in, 2 actions out, k at k_max: the same episodes as the stiffness version."""
    path = tmp_path / "position.pt"
    torch.jit.save(torch.jit.script(RotatePosition()), str(path))
    rc, position = transfer(tmp_path, "--policy", str(path), "--episodes", "2", "--sim-episodes", "0")
    assert rc == 0
    _, stiffness = transfer(tmp_path, "--policy", rotate_policy, "--episodes", "2", "--sim-episodes", "0")
    assert position["summary"]["robot"]["overall_success"][0] == 1.0
    assert [e["phi"] for e in position["episodes"]] == pytest.approx([e["phi"] for e in stiffness["episodes"]])
