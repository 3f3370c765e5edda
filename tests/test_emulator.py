"""The Python side of the robot stand-in: scape-emulate's input checks, fault specs, object placement
and the status of the C++ stand-in (its physics and protocol: cpp/tests/test_emulated_robot.cpp)."""
import math

import numpy as np
import pytest

from scape import _core
from scape.can.emulator import EmulatedNuFingers, Fault, RobotDynamics
from scape.can.motor_config import ACTUATOR_NAMES, load_motor_config
from scape.cli.emulate import main


@pytest.mark.parametrize("args, words", [
    (["--latency", "-1"], "--latency"),
    (["--backlash", "nan"], "--backlash"),
    (["--physics-dt", "0.1"], "--physics-dt"),
    (["--poll-interval", "0"], "--poll-interval"),
    (["--fault", "melt:T1_L"], "melt"),
    (["--fault", "drop:T9"], "unknown motor"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, words):
    assert main(["--can", "vcan0", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err and words in err, err


def test_a_missing_interface_is_one_line(capsys):
    assert main(["--can", "nocan7", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "nocan7" in err, err


def test_fault_specs_become_the_stand_ins_faults():
    f = Fault.parse("delay:T1_R=0.02@1.5+0.5", ACTUATOR_NAMES)
    assert f.as_tuple() == (1, 2, 0.02, 1.5, 0.5)
    assert Fault.parse("silence", ACTUATOR_NAMES).as_tuple() == (4, -1, 0.0, 0.0, 1e300)


def test_place_draws_objects_from_the_randomisation_ranges_and_reset_goes_home():
    bus = _core.LoopbackBus()
    robot = EmulatedNuFingers(load_motor_config(), bus=bus, domain_randomisation=True)
    placed = [robot.place(seed) for seed in range(5)]
    assert len({p["object_half_width"] for p in placed}) == 5
    for p in placed:
        assert 0.015 <= p["object_half_width"] <= 0.025 and 0 <= p["band_stiffness"] <= 100
        assert abs(p["object_offset"]) <= 0.005 and 3 * math.pi / 16 <= abs(p["goal"]) <= math.pi / 4
    robot.robot.advance(0.5)  # unpowered motors: the springs are relaxed, nothing moves much
    status = robot.status()
    assert status["sim_time"] == pytest.approx(0.5) and not any(status["enabled"])
    assert np.allclose(status["q"], robot.env.home_q, atol=1e-3)
    robot.reset(object_angle=0.3)
    assert robot.status()["sim_time"] == 0.0 and robot.status()["phi"] == pytest.approx(0.3)


def test_dynamics_reach_the_stand_in():
    robot = EmulatedNuFingers(load_motor_config(), bus=_core.LoopbackBus(),
                              dynamics=RobotDynamics(latency=0.002, backlash=0.01, torque_limit=3.0))
    e = robot.robot.effects
    assert (e.latency, e.backlash, e.torque_limit) == (0.002, 0.01, 3.0)
    with pytest.raises(ValueError, match="latency"):
        robot.set_dynamics(RobotDynamics(latency=-1.0))
