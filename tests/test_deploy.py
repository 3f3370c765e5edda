"""scape-deploy on the host: --sim with the scripted test policy and with a TorchScript policy,
--dry-run's error when the CAN interface is missing, and the loopback loop (no SocketCAN needed)."""
import json
import math

import numpy as np
import pytest

from scape.cli.deploy import main
from scape.deploy.policies import ScriptedPolicy


def summary(out: str) -> dict:
    line = next(l for l in reversed(out.splitlines()) if l.startswith("scape-deploy: summary "))
    return json.loads(line[len("scape-deploy: summary "):])


@pytest.mark.parametrize("goal", [0.6, -0.65])
def test_sim_applies_the_goal_and_the_scripted_policy_completes_the_task(capsys, goal):
    rc = main(["--sim", "--policy", "scripted:rotate", "--goal", str(goal), "--status-every", "0"])
    s = summary(capsys.readouterr().out)
    assert rc == 0
    assert s["goal"] == pytest.approx(goal)
    assert abs(s["phi"] - goal) < math.pi / 16 and s["success"], s
    assert s["safe"] and s["force_true_peak"] < s["fragility_threshold"], s
    assert s["force_true_peak"] > 0.3, s  # it did grasp the object
    assert not s["k_above_k_lim"]


def test_sim_runs_a_torchscript_policy_through_the_same_interface(tmp_path, capsys):
    torch = pytest.importorskip("torch")
    scripted = ScriptedPolicy("rotate")

    class Rotate(torch.nn.Module):  # (no postponed annotations in this file: TorchScript reads them)
        """The scripted policy as TorchScript: policy(observation, desired_goal) -> action, batched."""
        metadata_json: str

        def __init__(self):
            super().__init__()
            self.metadata_json = json.dumps(scripted.metadata)

        def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
            error = observation[:, 6]
            squeeze = torch.minimum(-10.0 * observation[:, 7], -10.0 * observation[:, 8])
            a_l = torch.where(squeeze < 0.8, torch.full_like(error, -0.3),
                              torch.where(squeeze > 1.6, torch.full_like(error, 0.2), torch.zeros_like(error)))
            a_t = torch.where(squeeze >= 0.5, torch.clamp(3.0 * error, -1.0, 1.0), torch.zeros_like(error))
            ones = torch.ones_like(error)
            return torch.stack([a_l, a_t, ones, ones], dim=1) + 0.0 * desired_goal

    path = tmp_path / "policy.pt"
    torch.jit.save(torch.jit.script(Rotate()), str(path))
    rc = main(["--sim", "--policy", str(path), "--goal", "0.6", "--status-every", "0"])
    s = summary(capsys.readouterr().out)
    assert rc == 0 and s["success"] and s["safe"], s


def test_dry_run_says_clearly_when_the_interface_is_missing(capsys):
    rc = main(["--dry-run", "--can", "nocan7", "--policy", "scripted:rotate"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "nocan7" in err and ("no CAN interface" in err or "no SocketCAN" in err), err


def test_a_wrong_policy_is_refused(tmp_path, capsys):
    rc = main(["--dry-run", "--can", "vcan0", "--policy", str(tmp_path / "missing.pt")])
    assert rc == 2
    assert "no such file" in capsys.readouterr().err


def test_the_hardware_loop_runs_over_the_loopback_bus():
    """The C++ loop on its real-time thread (start-up check, control, orderly stop) against the C++
    robot stand-in on its own thread, over the in-process loopback bus."""
    import time

    from scape import _core
    from scape.can.emulator import EmulatedNuFingers
    from scape.can.motor_config import backend_config, load_motor_config
    from scape.tasks.nufingers.robot import nufingers_controller_config

    config = load_motor_config()
    rate = 200.0
    bus = _core.LoopbackBus()
    robot = EmulatedNuFingers(config, bus=bus, sensor_rate_hz=rate)
    # The robot runs in an ordinary thread: on a shared machine it can stall for tens of ms. This
    # test is about start-up, control and stop; the timeouts have their own C++ tests.
    patient = dict(backend_config(config, rate_hz=rate), reply_timeout_cycles=100,
                   sensor_timeout_cycles=100)
    loop = _core.HardwareLoop.loopback(bus, patient, nufingers_controller_config(1 / rate),
                                       rate_hz=rate, realtime=False)
    loop.set_setpoint([0.04, 0.0, 0.04, 0.0], 1.0, 1.0)
    robot.start()
    loop.start()
    end = time.monotonic() + 10.0
    while loop.telemetry()["state"] != "running" and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.3)
    t = loop.telemetry()
    loop.stop()
    time.sleep(0.05)
    robot.stop()
    assert t["state"] == "running", t["fault"]
    assert loop.state == "stopped"
    s = loop.stats()
    assert s["cycles"] > 20 and s["tx_frames"] > 4 * 20
    status = robot.status()
    assert status["commands"] > 4 * 20 and status["sim_time"] > 0.2
    assert not any(status["enabled"])  # the orderly stop reached the robot


def one_line_error(capsys) -> str:
    """stderr of a refused run: exactly one line, no traceback."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("threshold", ["0", "-0.2", "nan"])
def test_a_success_threshold_out_of_range_is_refused_in_one_line(threshold, capsys):
    rc = main(["--sim", "--policy", "scripted:rotate", "--success-threshold", threshold])
    assert rc == 2
    assert one_line_error(capsys).startswith(
        "scape-deploy: error: argument --success-threshold: must be a finite number > 0")


@pytest.mark.parametrize("content", [b"not a policy\n", b""])
def test_a_file_that_is_not_a_policy_is_refused_in_one_line(tmp_path, capsys, content):
    path = tmp_path / "policy.txt"
    path.write_bytes(content)
    rc = main(["--can", "vcan0", "--dry-run", "--policy", str(path)])
    assert rc == 2
    line = one_line_error(capsys)
    assert str(path) in line and "not a TorchScript file" in line, line


def test_torchscript_without_metadata_is_refused_in_one_line(tmp_path, capsys):
    torch = pytest.importorskip("torch")

    class Bare(torch.nn.Module):
        def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
            return observation[:, :4] * 0.0 + desired_goal

    path = tmp_path / "bare.pt"
    torch.jit.save(torch.jit.script(Bare()), str(path))
    rc = main(["--can", "vcan0", "--dry-run", "--policy", str(path)])
    assert rc == 2
    assert "not a SCAPE policy" in one_line_error(capsys)


def test_scape_eval_and_scape_deploy_share_the_policy_loader(tmp_path, capsys):
    """The same file gets the same message from both (one reader: scape.input_files.read_policy)."""
    from scape.cli.evaluate import main as eval_main

    path = tmp_path / "policy.pt"
    path.write_text("hello\n")
    assert main(["--dry-run", "--can", "vcan0", "--policy", str(path)]) == 2
    deploy_line = one_line_error(capsys)
    assert eval_main(["--policy", str(path), "--episodes", "1"]) == 2
    eval_line = one_line_error(capsys)
    assert deploy_line.split(": ", 1)[1] == eval_line.split("error: ", 1)[1]


@pytest.mark.parametrize("goal", ["nan", "inf", "-inf", "2.0", "0.3", "-0.8"])
def test_a_goal_outside_the_envs_range_is_refused_in_one_line(capsys, goal):
    rc = main(["--sim", "--policy", "scripted:rotate", f"--goal={goal}", "--status-every", "0"])
    assert rc == 2
    line = one_line_error(capsys)
    assert "--goal" in line and "0.5890 <= |goal| <= 0.7854" in line, line


@pytest.mark.parametrize("goal", [0.5891, -0.7853])
def test_goals_at_the_ends_of_the_range_are_accepted(goal):
    from scape.tasks.nufingers.env import check_goal

    assert check_goal(goal) == goal


def test_a_loop_faster_than_the_sensor_board_is_refused_naming_both_rates(tmp_path, capsys):
    """A board that sends 50 joint frames/s: a 500 Hz loop would trip sensor_timeout."""
    from scape.paths import hardware_dir

    text = (hardware_dir() / "motors.yaml").read_text()
    assert "    rate_hz: 500            # joint frames" in text
    motors = tmp_path / "motors_slow_board.yaml"
    motors.write_text(text.replace("    rate_hz: 500            # joint frames", "    rate_hz: 50             # joint frames"))
    for mode in (["--dry-run"], []):
        rc = main(mode + ["--can", "vcan0", "--policy", "scripted:rotate", "--motors", str(motors), "--rate", "500"])
        assert rc == 2
        line = one_line_error(capsys)
        assert "500 Hz" in line and "50 Hz" in line and "sensor board" in line and "motors_slow_board.yaml" in line, line


def test_a_motor_map_whose_own_loop_rate_outruns_its_board_is_refused(tmp_path, capsys):
    import yaml

    from scape.can.motor_config import default_motor_config_path

    data = yaml.safe_load(default_motor_config_path().read_text())
    data["bus"]["sensor_board"]["rate_hz"] = 100  # the loop stays at 500 Hz
    path = tmp_path / "motors.yaml"
    path.write_text(yaml.safe_dump(data))
    rc = main(["--dry-run", "--can", "vcan0", "--policy", "scripted:rotate", "--motors", str(path)])
    assert rc == 2
    line = one_line_error(capsys)
    assert "500 Hz" in line and "100 Hz" in line and "loop.rate_hz" in line, line


@pytest.mark.parametrize("rate", ["0", "-5", "nan"])
def test_a_nonsense_rate_is_refused(capsys, rate):
    rc = main(["--dry-run", "--can", "vcan0", "--policy", "scripted:rotate", "--rate", rate])
    assert rc == 2
    assert "--rate" in one_line_error(capsys)
