"""scape-transfer: a policy on the emulated robot, through scape-deploy's path, beside its simulation.

    scape-transfer --policy RUN/policy.pt [--episodes 50] [--seed 10000] [--bus loopback|vcan0]
                   [--latency 0.001:0.003] [--backlash 0.004] [--friction 0.02] [--torque-limit 0]
                   [--encoder-resolution 0.000383] [--joint-noise 0.001] [--object-noise 0.005]
                   [--sim-episodes N] [--rate HZ] [--motors FILE] [--json FILE]

Each episode: a fresh object and goal drawn as the environment draws them for that seed (goal;
object half-width, band stiffness and offset from the domain-randomisation ranges), fresh robot
dynamics drawn from the given values or LO:HI ranges (latency, backlash, Coulomb friction, torque
limit, encoder resolution, joint and object sensor noise), then the policy through scape-deploy's
path: the policy driver (observation from the loop's telemetry, action law, set-point), the C++
real-time loop (CanBackend, StiffnessController), MIT frames on a CAN bus, the C++ robot stand-in.

``--bus loopback`` (default): the in-process loopback bus, the loop and the robot in lock-step on a
synthetic clock (no waiting: faster than real time, deterministic for a seed). ``--bus vcan0`` (or
any SocketCAN interface): the loop on its real-time thread and the robot on its own thread, paced to
real time; the policy steps every 0.2 s of the robot's simulated clock.

Reported: overall, task and safety success with Wilson 95 % intervals and the peak ground-truth
contact force (filtered as the env filters it), for the robot and for ``--sim-episodes`` episodes
(default: --episodes) of the same policy in simulation with the same seeds (the env with its
training uncertainties). Success: |phi - goal| < pi/16 at the end (ground truth); safe: the peak
force of the episode below the fragility threshold (4.5 N); overall: both, and no fault.
Exit status: 0 done, 2 bad input, 130 / 143 stopped by SIGINT / SIGTERM.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict

import numpy as np

from scape.cli import arguments
from scape.cli.signals import command, write_atomic

DYNAMICS = {  # option -> (RobotDynamics field, default)
    "latency": ("latency", "0.001:0.003"),
    "backlash": ("backlash", "0.004"),
    "friction": ("friction", "0.02"),
    "torque-limit": ("torque_limit", "0"),
    "encoder-resolution": ("encoder_resolution", f"{2 * math.pi / 16384:.6g}"),
    "joint-noise": ("joint_noise", "0.001"),
    "object-noise": ("object_noise", "0.005"),
}
EPISODE_STEPS = 75  # 15 s of 0.2 s policy steps, the env's episode


class TransferError(ValueError):
    pass


def parse_range(text: str, option: str) -> tuple[float, float]:
    """``X`` or ``LO:HI``: numbers >= 0, LO <= HI."""
    try:
        parts = [float(p) for p in text.split(":")]
    except ValueError:
        parts = []
    if len(parts) not in (1, 2) or not all(math.isfinite(p) and p >= 0 for p in parts) or parts[0] > parts[-1]:
        raise TransferError(f"--{option} {text!r}: expected a number >= 0 or LO:HI with 0 <= LO <= HI")
    return parts[0], parts[-1]


def dynamics_range(text: str) -> str:
    """A dynamics option's ``X`` or ``LO:HI``, checked; the text itself (it is reported as given)."""
    try:
        parse_range(text, "")
    except TransferError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0 or LO:HI with 0 <= LO <= HI, "
                                         f"got {text!r}") from None
    return text


dynamics_range.bad = ["-1", "nan", "3:1", "1:2:3", "x"]   # type: ignore[attr-defined]


def draw_dynamics(ranges: dict, rng: np.random.Generator):
    from scape.can.emulator import RobotDynamics

    return RobotDynamics(**{field: float(rng.uniform(lo, hi)) if hi > lo else lo
                            for field, (lo, hi) in ranges.items()})


def build_parser() -> argparse.ArgumentParser:
    p = arguments.Parser(prog="scape-transfer", description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, type=arguments.policy,
                   help="TorchScript policy (policy.pt) or scripted:NAME")
    p.add_argument("--episodes", type=arguments.count(1), default=50)
    p.add_argument("--seed", type=arguments.seed, default=10_000, help="seed of the first episode (as scape-eval)")
    p.add_argument("--bus", default="loopback", help="loopback (in process, lock-step) or a SocketCAN interface")
    for option, (_, default) in DYNAMICS.items():
        p.add_argument(f"--{option}", type=dynamics_range, default=default, metavar="X|LO:HI",
                       help=f"default {default}")
    p.add_argument("--sim-episodes", type=arguments.count(0), default=None, help="episodes in simulation (default --episodes; 0: none)")
    p.add_argument("--rate", type=arguments.positive, default=None, help="loop rate (Hz), default loop.rate_hz of the motor map")
    p.add_argument("--motors", type=arguments.input_file, default=None, help="motor map (default hardware/nufingers/motors.yaml)")
    p.add_argument("--no-realtime", action="store_true", help="vcan: no SCHED_FIFO / mlockall")
    p.add_argument("--json", type=arguments.output_file, default=None, metavar="FILE",
                   help="write the episodes and the summary here")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    return p


def start_loop(loop, robot, rate: float, startup_s: float, lockstep: bool) -> dict:
    """Enter motor mode and pass the start-up check; the telemetry after it (lock-step: within the
    start-up timeout's cycles; real time: within the timeout + 2 s, as scape-deploy waits)."""
    from scape import _core

    end = time.monotonic() + startup_s + 2.0
    for _ in range(int(startup_s * rate) + 2 if lockstep else 1 << 30):
        if lockstep:
            _core.step_lockstep(loop, robot.robot, 1)
        else:
            time.sleep(0.01)
        t = loop.telemetry()
        if t["state"] not in ("idle", "starting") or (not lockstep and time.monotonic() > end):
            return t
    return loop.telemetry()


def drive_lockstep(loop, robot, driver, t: dict, rate: float) -> str | None:
    from scape import _core
    from scape.deploy.driver import POLICY_DT

    cycles = int(round(POLICY_DT * rate))
    for _ in range(EPISODE_STEPS):
        driver.step(loop, t)
        _core.step_lockstep(loop, robot.robot, cycles)
        t = loop.telemetry()
        if t["state"] != "running":
            return f"{t['fault']} (motor {t['fault_motor']})"
    return None


def drive_realtime(loop, robot, driver, duration: float) -> str | None:
    """The policy every 0.2 s of the robot's simulated clock (as scape-deploy --policy-clock sensor)."""
    from scape.deploy.driver import POLICY_DT
    from scape.deploy.sensor_clock import CLOCK_EPS, SENSOR_CLOCK_WALL_FACTOR

    sim0 = robot.status()["sim_time"]
    wall0 = time.monotonic()
    next_policy = 0.0
    while True:
        elapsed = robot.status()["sim_time"] - sim0
        if elapsed >= duration - CLOCK_EPS:
            return None
        if time.monotonic() - wall0 > duration * SENSOR_CLOCK_WALL_FACTOR + 5.0:
            return f"too slow: {elapsed:.2f} s of robot time in {time.monotonic() - wall0:.1f} s"
        t = loop.telemetry()
        if t["state"] != "running":
            return f"{t['fault']} (motor {t['fault_motor']})"
        if elapsed >= next_policy - CLOCK_EPS:
            driver.step(loop, t)
            next_policy += POLICY_DT
            if next_policy <= elapsed:  # never a burst of steps to catch up
                next_policy = elapsed + POLICY_DT
        time.sleep(0.002)


def robot_episode(robot, args, config, policy, rate: float, seed: int, dynamics, threshold: float,
                  fragility: float) -> dict:
    from scape import _core
    from scape.can.motor_config import backend_config
    from scape.deploy.driver import POLICY_DT, PolicyDriver
    from scape.tasks.nufingers.robot import nufingers_controller_config

    lockstep = args.bus == "loopback"
    robot.set_dynamics(dynamics)
    placed = robot.place(seed)
    options = dict(rate_hz=rate, realtime=not (lockstep or args.no_realtime),
                   setpoint_timeout_s=config.loop.setpoint_timeout_s, safe_k=config.loop.safe_k)
    bc, cc = backend_config(config, rate_hz=rate), nufingers_controller_config(1.0 / rate)
    loop = _core.HardwareLoop.loopback(robot.bus, bc, cc, **options) if lockstep else \
        _core.HardwareLoop(args.bus, bc, cc, **options)
    if not lockstep:
        loop.start()
    t = start_loop(loop, robot, rate, config.loop.startup_timeout_s, lockstep)
    driver = PolicyDriver(policy, placed["goal"])
    if t["state"] != "running":
        fault = f"start-up: {t['fault']} (motor {t['fault_motor']})"
    elif lockstep:
        fault = drive_lockstep(loop, robot, driver, t, rate)
    else:
        fault = drive_realtime(loop, robot, driver, EPISODE_STEPS * POLICY_DT)
    if lockstep:
        loop.finish_steps()
        robot.robot.advance(1.0 / rate)
    else:
        loop.stop()
    s = robot.status()
    task = fault is None and abs(s["phi"] - placed["goal"]) < threshold
    safe = s["force_peak"] < fragility
    return {"seed": seed, **placed, "dynamics": asdict(dynamics), "phi": s["phi"], "fault": fault,
            "task_success": bool(task), "safe": bool(safe), "overall_success": bool(task and safe),
            "force_peak": s["force_peak"], "policy_steps": driver.steps, "replies_lost": loop.telemetry()["replies_lost"]}


def sim_episodes(policy, control: str, n: int, seed: int) -> list[dict]:
    """The same policy in simulation (the env with its training uncertainties), seeds seed.."""
    from scape.tasks import get_task

    env = get_task("nufingers").make(control, True)
    rows = []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        peak, safe = 0.0, True
        for _ in range(EPISODE_STEPS):
            action = np.clip(np.asarray(policy(obs["observation"], obs["desired_goal"]), dtype=np.float64), -1, 1)
            obs, _, _, _, info = env.step(action)
            peak = max(peak, info["force_true_peak"])
            safe = safe and info["is_safe"]
        task = bool(info["is_success"])
        rows.append({"seed": seed + i, "task_success": task, "safe": bool(safe),
                     "overall_success": task and bool(safe), "force_peak": peak})
    env.close()
    return rows


def summarise(rows: list[dict]) -> dict:
    from scape.learner.rollout import wilson_interval

    n = len(rows)
    out = {"episodes": n}
    for key in ("overall_success", "task_success", "safe"):
        k = sum(r[key] for r in rows)
        out[key] = (k / n if n else math.nan, wilson_interval(k, n))
    peaks = [r["force_peak"] for r in rows]
    out["force_peak_mean"] = float(np.mean(peaks)) if peaks else math.nan
    out["force_peak_max"] = float(np.max(peaks)) if peaks else math.nan
    out["faults"] = sum(1 for r in rows if r.get("fault"))
    return out


def report(name: str, s: dict) -> str:
    cells = [f"{s[k][0]:.3f} [{s[k][1][0]:.3f}, {s[k][1][1]:.3f}]" for k in ("overall_success", "task_success", "safe")]
    return (f"  {name:10s} {s['episodes']:4d}  " + "  ".join(f"{c:22s}" for c in cells)
            + f"  {s['force_peak_mean']:.2f} / {s['force_peak_max']:.2f} N  faults {s.get('faults', 0)}")


def check_args(args, config) -> tuple[float, dict]:
    from scape.cli.deploy import deploy_rate_problem

    arguments.check_seeds("--seed", args.seed, max(args.episodes, args.sim_episodes or 0))
    arguments.refuse_existing("--json", args.json, args.force)
    if args.bus == "loopback" and args.no_realtime:
        raise TransferError("--no-realtime does not apply with --bus loopback (no real-time thread)")
    args.sensor_rate = None
    problem = deploy_rate_problem(args, config)
    if problem:
        raise TransferError(problem)
    ranges = {field: parse_range(getattr(args, option.replace("-", "_")), option)
              for option, (field, _) in DYNAMICS.items()}
    if ranges["latency"][1] >= 0.5:
        raise TransferError("--latency must stay below 0.5 s")
    return (config.loop.rate_hz if args.rate is None else args.rate), ranges


def open_robot(args, config):
    from scape import _core
    from scape.can.emulator import EmulatedNuFingers

    if args.bus == "loopback":
        bus = _core.LoopbackBus()
        robot = EmulatedNuFingers(config, bus=bus, domain_randomisation=True)
        robot.bus = bus
        return robot
    from scape.deploy.bus import bus_problem

    problem = bus_problem(args.bus)
    if problem:
        raise TransferError(f"bus {args.bus} cannot be opened: {problem.replace(', or use --sim', ', or use --bus loopback')}")
    robot = EmulatedNuFingers(config, interface=args.bus, domain_randomisation=True)
    robot.start()
    return robot


@command("scape-transfer")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from scape.can.motor_config import MotorConfigError
    from scape.input_files import read_motor_map
    from scape.deploy.policies import load_policy
    from scape.tasks.nufingers.env import NuFingersEnv

    try:
        config = read_motor_map(args.motors)
        rate, ranges = check_args(args, config)
        policy = load_policy(args.policy)
        robot = open_robot(args, config)
    except (MotorConfigError, ValueError, RuntimeError) as error:
        print(f"scape-transfer: {error}", file=sys.stderr)
        return 2
    probe = NuFingersEnv(uncertainties=False, domain_randomisation=False)
    threshold, fragility = probe.success_threshold, probe.fragility_threshold
    rng = np.random.default_rng(args.seed)
    t0 = time.monotonic()
    rows = []
    try:
        for i in range(args.episodes):
            rows.append(robot_episode(robot, args, config, policy, rate, args.seed + i, draw_dynamics(ranges, rng),
                                      threshold, fragility))
    finally:
        robot.stop()
    robot_wall = time.monotonic() - t0
    n_sim = args.episodes if args.sim_episodes is None else args.sim_episodes
    control = policy.metadata.get("control", "stiffness")
    sim_rows = sim_episodes(policy, control, n_sim, args.seed) if n_sim else []
    summary = {"robot": summarise(rows), "sim": summarise(sim_rows) if sim_rows else None}
    print(f"policy {args.policy}: method {policy.metadata.get('method')}; seeds {args.seed}..{args.seed + args.episodes - 1}; "
          f"bus {args.bus}{' (lock-step, synthetic clock)' if args.bus == 'loopback' else ' (real time)'}, "
          f"loop {rate:g} Hz; robot episodes took {robot_wall:.1f} s")
    print("  dynamics: " + ", ".join(f"{o} {getattr(args, o.replace('-', '_'))}" for o in DYNAMICS))
    print(f"  {'':10s} {'n':>4s}  {'overall [95% CI]':22s}  {'task':22s}  {'safe':22s}  peak force mean / max")
    if summary["sim"]:
        print(report("simulation", summary["sim"]))
    print(report("robot", summary["robot"]))
    if summary["sim"] and summary["sim"]["overall_success"][0] > 0:
        ratio = summary["robot"]["overall_success"][0] / summary["sim"]["overall_success"][0]
        summary["overall_ratio"] = ratio
        print(f"  robot / simulation overall success: {ratio:.3f}")
    if args.json:
        write_atomic(args.json, json.dumps({"args": vars(args), "summary": summary, "episodes": rows,
                                            "sim_episodes": sim_rows}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
