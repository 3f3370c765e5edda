"""scape-deploy: run a stiffness policy on NuFingers over CAN, through the C++ real-time loop.

    scape-deploy --can can0 --policy RUN/policy.pt [--goal 0.6] [--duration 15]
                 [--log-bus run.log] [--log-csv run.csv] [--dry-run] [--sim]

The policy (TorchScript: policy(observation, desired_goal) -> action) runs at the environment's
policy rate (5 Hz), by default on this machine's clock; ``--policy-clock sensor`` paces it (and
``--duration``) by the sensor board's joint frames instead, one per ``1/--sensor-rate`` s of the
robot's time (an emulated robot's simulated clock, which may run slower than real time). Each
action goes through the action law into a set-point (x_d, k, k_lim) for the
C++ loop, which runs the stiffness controller at the loop rate and sends one MIT command per motor.
``--policy scripted:rotate`` / ``scripted:hold`` / ``scripted:stiff`` are built-in scripted policies.
Exit status: 0 run completed, 1 fault or, on the sensor clock, a robot far slower than real time
(motors were switched off), 2 bad configuration or policy, 130 / 143 stopped by SIGINT / SIGTERM
(motors switched off, the summary printed).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import signal
import sys
import time

import numpy as np

from scape.cli import arguments
from scape.cli.signals import command, exit_status
from scape.deploy.bus import bus_problem
from scape.deploy.driver import POLICY_DT, PolicyDriver
from scape.deploy.policies import load_policy
from scape.deploy.sensor_clock import CLOCK_EPS, SENSOR_CLOCK_WALL_FACTOR, SensorClock
from scape.tasks.nufingers.env import GOAL_MAX, GOAL_MIN, check_goal
from scape.tasks.nufingers.observation import observation_size


def build_parser() -> argparse.ArgumentParser:
    p = arguments.Parser(prog="scape-deploy", description=__doc__.split("\n\n")[0])
    p.add_argument("--can", default=None, help="SocketCAN interface (default can0)")
    p.add_argument("--policy", required=True, type=arguments.policy,
                   help="TorchScript policy file or scripted:NAME")
    p.add_argument("--goal", type=goal_angle, default=0.6,
                   help=f"object goal angle phi_goal (rad), {GOAL_MIN:.3f} <= |goal| <= {GOAL_MAX:.3f} (the env's goals)")
    p.add_argument("--duration", type=arguments.positive, default=15.0, help="run time (s), default one episode (15 s)")
    p.add_argument("--rate", type=arguments.positive, default=None,
                   help="loop rate (Hz), default loop.rate_hz of the motor map; at most its sensor board's rate_hz")
    p.add_argument("--motors", type=arguments.input_file, default=None, help="motor map (default hardware/nufingers/motors.yaml)")
    p.add_argument("--log-bus", type=arguments.output_file, default=None, metavar="FILE", help="record the bus (candump format)")
    p.add_argument("--log-csv", type=arguments.output_file, default=None, metavar="FILE", help="record the run (CSV, one row per status poll)")
    p.add_argument("--dry-run", action="store_true", help="check config, policy and bus; do not enable motors")
    p.add_argument("--sim", action="store_true", help="run the same policy path against the MuJoCo model")
    p.add_argument("--no-realtime", action="store_true", help="do not ask for SCHED_FIFO / mlockall")
    p.add_argument("--status-every", type=arguments.non_negative, default=1.0, help="live status line every N s (0: off)")
    p.add_argument("--policy-clock", choices=("wall", "sensor"), default="wall",
                   help="pace the policy and --duration by this machine's clock (wall) or by the sensor "
                        "board's joint frames (sensor: the robot's time; for an emulated robot)")
    p.add_argument("--sensor-rate", type=arguments.positive, default=None,
                   help="joint frames per second of robot time (--policy-clock sensor; default: the sensor board's "
                        "bus.sensor_board.rate_hz in the motor map)")
    p.add_argument("--success-threshold", type=arguments.positive, default=math.pi / 16, help="|phi - goal| for success (rad)")
    p.add_argument("--force", action="store_true", help="replace an existing --log-bus or --log-csv file")
    return p


def goal_angle(text: str) -> float:
    """--goal: a goal the env draws (check_goal)."""
    try:
        return check_goal(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


goal_angle.bad = ["nan", "inf", "0.3", "2.0", "x"]   # type: ignore[attr-defined]


def check_modes(args: argparse.Namespace) -> None:
    """Options that do not apply in the chosen mode are refused, and no log replaced unasked."""
    if args.sim:
        arguments.refuse_in_mode("--sim (the MuJoCo model: no bus, no motors, no loop clock)", {
            "--can": args.can, "--motors": args.motors, "--dry-run": args.dry_run,
            "--log-bus": args.log_bus, "--log-csv": args.log_csv, "--rate": args.rate,
            "--sensor-rate": args.sensor_rate, "--no-realtime": args.no_realtime,
            "--policy-clock sensor": args.policy_clock == "sensor" or None})
    args.can = args.can or "can0"
    if args.sensor_rate is not None and args.policy_clock != "sensor":
        raise arguments.UsageError("--sensor-rate applies only with --policy-clock sensor")
    if args.log_bus is not None and args.log_csv is not None and \
            args.log_bus.resolve() == args.log_csv.resolve():
        raise arguments.UsageError("--log-bus and --log-csv name the same file")
    arguments.refuse_existing("--log-bus", args.log_bus, args.force)
    arguments.refuse_existing("--log-csv", args.log_csv, args.force)


CSV_FIELDS = ["time", "state", "fault", "watchdog", "k", "k_lim", "object_angle", "object_force"] + \
    [f"{n}_{i}" for n in ("q", "x", "x_d", "force", "motor_command", "motor_position") for i in range(4)] + \
    ["replies_lost", "sensor_frames_lost", "invalid_frames"]


def csv_row(t: dict) -> dict:
    row = {k: t[k] for k in ("time", "state", "fault", "watchdog", "k", "k_lim", "object_angle", "object_force",
                             "replies_lost", "sensor_frames_lost", "invalid_frames")}
    for n in ("q", "x", "x_d", "force", "motor_command", "motor_position"):
        for i in range(4):
            row[f"{n}_{i}"] = t[n][i]
    return row


def status_line(t: dict, s: dict) -> str:
    cycles = max(1, s["cycles"])
    rate = 1e9 * (cycles - 1) / s["period_sum_ns"] if s["period_sum_ns"] > 0 else 0.0
    return (f"[{t['time']:6.2f}s] {t['state']:<8} rate {rate:6.1f} Hz misses {s['deadline_misses']} "
            f"phi {t['object_angle']:+.3f} F_L {t['force'][0]:+.2f} F_R {t['force'][2]:+.2f} N "
            f"k {t['k']:.2f}/{t['k_lim']:.2f}{' WATCHDOG' if t['watchdog'] else ''} "
            f"lost {t['replies_lost']}")


def loop_rate(args, config) -> float:
    return config.loop.rate_hz if args.rate is None else args.rate


def deploy_rate_problem(args, config) -> str | None:
    """Why the loop rate (--rate, else the motor map's loop.rate_hz) cannot run on this robot, or None:
    it must be positive and no faster than the sensor board sends joint frames."""
    from scape.can.motor_config import loop_rate_problem

    rate = loop_rate(args, config)
    source = "--rate" if args.rate is not None else f"loop.rate_hz of {config.path.name}"
    if not math.isfinite(rate) or rate <= 0:
        return f"{source} = {rate:g} Hz must be a positive number"
    if rate > 2000:
        return f"{source} = {rate:g} Hz is above 2000 Hz, more than one bus can carry"
    problem = loop_rate_problem(rate, config.bus.sensor_rate_hz)
    if problem:
        return f"{source} = {rate:g} Hz: {problem} (motor map {config.path.name})"
    if args.sensor_rate is not None and (not math.isfinite(args.sensor_rate) or args.sensor_rate <= 0):
        return f"--sensor-rate = {args.sensor_rate:g} must be a positive number"
    return None


def check_policy(policy, goal: float) -> None:
    """One call on a neutral observation: the policy must return finite numbers, 4 in stiffness
    control, 2 in position control (its metadata's ``control``)."""
    stiffness = policy.metadata.get("control", "stiffness") == "stiffness"
    obs_dim, action_dim = observation_size(stiffness), 4 if stiffness else 2
    action = np.asarray(policy(np.zeros(obs_dim), np.array([goal])), dtype=np.float64).reshape(-1)
    if action.shape != (action_dim,) or not np.isfinite(action).all():
        raise ValueError(f"policy returned {action!r} for a {obs_dim}-entry observation; expected "
                         f"{action_dim} finite numbers")


def dry_run(args, config, policy) -> int:
    import can

    print(f"scape-deploy: motor map {config.path} ok: motors "
          + ", ".join(f"{m.name}=0x{m.can_id:03x}" for m in config.motors)
          + f"; loop {loop_rate(args, config):g} Hz, sensor board {config.bus.sensor_rate_hz:g} Hz")
    try:
        check_policy(policy, args.goal)
    except (ValueError, RuntimeError) as error:
        print(f"scape-deploy: {error}", file=sys.stderr)
        return 2
    print(f"scape-deploy: policy ok: {json.dumps(policy.metadata)[:200]}")
    problem = bus_problem(args.can)
    if problem:
        print(f"scape-deploy: bus {args.can} cannot be opened: {problem}", file=sys.stderr)
        return 2
    try:
        bus = can.Bus(interface="socketcan", channel=args.can)
    except (OSError, can.CanError, ValueError) as error:
        print(f"scape-deploy: bus {args.can} cannot be opened: {error}", file=sys.stderr)
        return 2
    seen: dict[int, int] = {}
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        msg = bus.recv(timeout=0.05)
        if msg is not None:
            seen[msg.arbitration_id] = seen.get(msg.arbitration_id, 0) + 1
    bus.shutdown()
    print(f"scape-deploy: bus {args.can} open; ids heard in 0.5 s (motors stay disabled): "
          + (", ".join(f"0x{i:03x}x{n}" for i, n in sorted(seen.items())) or "none"))
    return 0


def run_sim(args, policy) -> int:
    """The same policy path against the MuJoCo model (nominal object, no uncertainties): the env's
    observation builder, the goal given to the policy as desired_goal, one action per policy step."""
    from scape.tasks.nufingers.env import NuFingersEnv
    from scape.tasks.nufingers.observation import build_observation

    env = NuFingersEnv(control="stiffness", uncertainties=False, domain_randomisation=False,
                       success_threshold=args.success_threshold)
    obs, info = env.reset(seed=0)
    env.goal = float(args.goal)  # the goal of this run, not the one reset drew
    c = env.controller
    vector = build_observation(env.observer.task_position(env.joint_angles), np.zeros(4),
                               float(obs["achieved_goal"][0]), env.goal, np.asarray(c.force_estimate), c.k, c.k_lim,
                               env.k_max, True)
    goal = np.array([env.goal])
    steps = int(round(args.duration / env.dt))
    peak, safe, k_over = 0.0, True, False
    for step in range(steps):
        action = np.clip(np.asarray(policy(vector, goal), dtype=np.float64), -1.0, 1.0)
        obs, _, _, _, info = env.step(action)
        vector = obs["observation"]
        peak = max(peak, info["force_true_peak"])
        safe = safe and info["is_safe"]
        k_over = k_over or info["k"] > info["k_lim"] + 1e-12
        if args.status_every > 0 and (step + 1) % max(1, int(round(args.status_every / env.dt))) == 0:
            print(f"scape-deploy: [{(step + 1) * env.dt:6.2f}s] sim phi {obs['achieved_goal'][0]:+.3f} "
                  f"F_true {info['force_true']:.2f} N k {info['k']:.2f}/{info['k_lim']:.2f}", flush=True)
    phi = float(obs["achieved_goal"][0])
    summary = {"mode": "sim", "result": "completed", "phi": phi, "goal": env.goal, "steps": steps,
               "success": bool(info["is_success"]), "safe": bool(safe), "force_true_peak": peak,
               "fragility_threshold": env.fragility_threshold, "k_above_k_lim": bool(k_over),
               "k": float(info["k"]), "k_lim": float(info["k_lim"])}
    print("scape-deploy: summary " + json.dumps(summary), flush=True)
    return 0


@command("scape-deploy")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from scape import _core
    from scape.can.bus_log import BusLogger
    from scape.can.motor_config import MotorConfigError, backend_config
    from scape.input_files import read_motor_map
    from scape.tasks.nufingers.robot import nufingers_controller_config

    try:
        check_modes(args)
    except arguments.UsageError as error:
        return arguments.fail("scape-deploy", error)
    try:
        config = read_motor_map(args.motors)
        policy = load_policy(args.policy)
    except (MotorConfigError, ValueError) as error:
        print(f"scape-deploy: {error}", file=sys.stderr)
        return 2
    if not args.sim:
        problem = deploy_rate_problem(args, config)
        if problem:
            print(f"scape-deploy: {problem}", file=sys.stderr)
            return 2
    if args.dry_run:
        return dry_run(args, config, policy)
    if args.sim:
        return run_sim(args, policy)

    problem = bus_problem(args.can)
    if problem:
        print(f"scape-deploy: bus {args.can} cannot be opened: {problem}", file=sys.stderr)
        return 2
    rate = loop_rate(args, config)
    try:
        loop = _core.HardwareLoop(args.can, backend_config(config, rate_hz=rate), nufingers_controller_config(1.0 / rate),
                                  rate_hz=rate, realtime=not args.no_realtime,
                                  setpoint_timeout_s=config.loop.setpoint_timeout_s, safe_k=config.loop.safe_k)
    except RuntimeError as error:
        print(f"scape-deploy: {error}", file=sys.stderr)
        return 2
    clock = None
    if args.policy_clock == "sensor":
        try:
            clock = SensorClock(args.can, config.bus.joints_id, args.sensor_rate or config.bus.sensor_rate_hz)
        except OSError as error:
            print(f"scape-deploy: sensor clock on {args.can}: {error}", file=sys.stderr)
            return 2
    logger = BusLogger(args.can, args.log_bus) if args.log_bus else None
    csv_file = open(args.log_csv, "w", newline="") if args.log_csv else None
    writer = csv.DictWriter(csv_file, fieldnames=CSV_FIELDS) if csv_file else None
    if writer:
        writer.writeheader()

    stop = {"signal": None}

    def on_signal(signum, frame):  # noqa: ARG001
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    driver = PolicyDriver(policy, args.goal)
    result = "completed"
    t = loop.telemetry()
    elapsed = 0.0
    try:
        loop.start()
        t_start = time.monotonic()
        while time.monotonic() - t_start < config.loop.startup_timeout_s + 2.0:
            t = loop.telemetry()
            if t["state"] != "starting" and t["state"] != "idle":
                break
            time.sleep(0.01)
        if t["state"] != "running":
            result = f"start-up failed: {t['fault']} (motor {t['fault_motor']})"
        else:
            t_run = time.monotonic()
            clock_start = clock.time() if clock else 0.0

            def run_time() -> float:  # s since the run started, on the policy's clock
                return clock.time() - clock_start if clock else time.monotonic() - t_run

            next_policy = 0.0
            next_status = 0.0
            wall_limit = args.duration * SENSOR_CLOCK_WALL_FACTOR + 5.0
            while stop["signal"] is None:
                elapsed = run_time()
                if elapsed >= args.duration - CLOCK_EPS:
                    break
                wall = time.monotonic() - t_run
                if clock and wall >= wall_limit:
                    result = (f"too slow: the sensor clock advanced {elapsed:.2f} s in {wall:.1f} s of real time "
                              f"(limit {wall_limit:.0f} s)")
                    break
                t = loop.telemetry()
                if t["state"] != "running":
                    result = f"fault: {t['fault']} (motor {t['fault_motor']}, detail {t['fault_detail']})"
                    break
                if elapsed >= next_policy - CLOCK_EPS:
                    driver.step(loop, t)
                    next_policy += POLICY_DT
                    if next_policy <= elapsed:  # never a burst of steps to catch up: the next one a full step on
                        next_policy = elapsed + POLICY_DT
                if writer:
                    writer.writerow(csv_row(t))
                if args.status_every > 0 and wall >= next_status:
                    line = status_line(t, loop.stats())
                    print("scape-deploy: " + line + (f" clock {elapsed:6.2f}s" if clock else ""), flush=True)
                    next_status += args.status_every
                time.sleep(0.02)
            if stop["signal"] is not None:
                result = f"stopped by signal {signal.Signals(stop['signal']).name}"
    finally:
        loop.stop()  # exit motor mode on every motor
        t = loop.telemetry()
        s = loop.stats()
        if writer:
            writer.writerow(csv_row(t))
            csv_file.close()
        if logger:
            time.sleep(0.05)
            logger.close()
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if clock:
            clock.close()
    cycles = max(1, s["cycles"])
    summary = {
        "result": result, "state": t["state"], "fault": t["fault"], "fault_motor": t["fault_motor"],
        "phi": t["object_angle"], "goal": args.goal,
        "success": result == "completed" and abs(t["object_angle"] - args.goal) < args.success_threshold,
        "object_force": t["object_force"], "k": t["k"], "k_lim": t["k_lim"], "cycles": s["cycles"],
        "rate_hz": 1e9 * (cycles - 1) / s["period_sum_ns"] if s["period_sum_ns"] > 0 else 0.0,
        "deadline_misses": s["deadline_misses"], "replies_lost": t["replies_lost"],
        "invalid_frames": t["invalid_frames"], "realtime_warning": s["realtime_warning"],
        "policy_clock": args.policy_clock, "run_time": round(elapsed, 3), "policy_steps": driver.steps,
    }
    print("scape-deploy: summary " + json.dumps(summary), flush=True)
    if result.startswith(("fault", "start-up", "too slow")):
        return 1
    if stop["signal"] is not None:
        print(f"scape-deploy: stopped by {signal.Signals(stop['signal']).name}; the motors are off",
              file=sys.stderr)
        return exit_status(stop["signal"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
