"""scape-emulate: the NuFingers robot in software on a CAN bus (four MIT motors + sensor board).

    scape-emulate --can vcan0 [--latency 0.0005] [--backlash 0.002] [--friction 0.05]
                  [--torque-limit 5] [--joint-noise 0.001] [--object-noise 0.01]
                  [--fault drop:T2_L@2.0] [--fault silence@5] [--duration 30] [--control stdin]

The robot is the C++ stand-in (``scape._core.EmulatedRobot``) on its own thread: the physics paced
to real time (its simulated clock slows down where the machine cannot keep up), the bus served
between physics steps. With ``--control stdin`` one emulator serves many runs: it reads one command
per line on stdin and answers each with one line ``scape-emulate: ok {JSON status}`` (or
``scape-emulate: error ...``): ``reset [SPEC ...]`` (home posture, motors off, fault clock stopped
until the next enter-motor-mode, counters zero, the given faults replace the old ones), ``status``,
``quit``. End of input also ends it.
Exit status: 0 after --duration or quit, 2 bad input, 130 / 143 stopped by SIGINT / SIGTERM.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time

from scape.cli import arguments
from scape.cli.signals import command, exit_status


def build_parser() -> argparse.ArgumentParser:
    p = arguments.Parser(prog="scape-emulate", description=__doc__.split("\n\n")[0])
    p.add_argument("--can", required=True, help="SocketCAN interface, e.g. vcan0")
    p.add_argument("--motors", type=arguments.input_file, default=None, help="motor map (default hardware/nufingers/motors.yaml)")
    p.add_argument("--sensor-rate", type=arguments.positive, default=None,
                   help="joint frames per second (default: the board's bus.sensor_board.rate_hz in the motor map)")
    p.add_argument("--latency", type=arguments.non_negative, default=0.0, help="reply latency (s)")
    p.add_argument("--backlash", type=arguments.non_negative, default=0.0, help="backlash between rotor and pulley (rad)")
    p.add_argument("--friction", type=arguments.non_negative, default=0.0, help="Coulomb friction on the rotor (N m)")
    p.add_argument("--torque-limit", type=arguments.non_negative, default=0.0, help="motor torque limit (N m; 0: the motor model's)")
    p.add_argument("--encoder-resolution", type=arguments.non_negative, default=0.0, help="rad per count of the motor encoder")
    p.add_argument("--joint-noise", type=arguments.non_negative, default=0.0, help="joint encoder noise, standard deviation (rad)")
    p.add_argument("--object-noise", type=arguments.non_negative, default=0.0, help="object angle noise, standard deviation (rad)")
    p.add_argument("--object-angle", type=arguments.finite, default=0.0, help="initial object angle (rad)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="KIND[:MOTOR][=VALUE][@START[+DURATION]]; KIND: drop, delay (VALUE s), corrupt, "
                        "error (VALUE = code), silence, sensor-silence; START s after enter-motor-mode")
    p.add_argument("--duration", type=arguments.non_negative, default=0.0, help="exit after this many seconds (0: run until killed)")
    p.add_argument("--status-every", type=arguments.non_negative, default=0.0, help="print status every N s (0: never)")
    p.add_argument("--physics-dt", type=arguments.number(0.0, 0.01, low_open=True), default=0.002, help="physics step (s)")
    p.add_argument("--max-lag", type=arguments.positive, default=0.02,
                   help="s the physics may fall behind real time before its simulated clock slows down instead")
    p.add_argument("--poll-interval", type=arguments.number(0.0, 0.01, low_open=True), default=50e-6,
                   help="s between the robot's bus polls while it waits for a physics step (default 5e-5)")
    p.add_argument("--seed", type=arguments.seed, default=0)
    p.add_argument("--control", choices=("none", "stdin"), default="none",
                   help="stdin: take reset/status/quit commands on stdin (one emulator for many runs)")
    return p


def serve(emulator, args) -> None:
    """The stdin control channel (see the module docstring)."""
    from scape.can.emulator import Fault
    from scape.can.motor_config import ACTUATOR_NAMES

    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        try:
            if words[0] == "quit":
                print("scape-emulate: ok " + json.dumps(emulator.status()), flush=True)
                return
            if words[0] == "reset":
                faults = [Fault.parse(w, ACTUATOR_NAMES) for w in words[1:]]
                emulator.reset(object_angle=args.object_angle, faults=faults)
            elif words[0] != "status":
                raise ValueError(f"unknown command {words[0]!r} (reset [SPEC ...], status, quit)")
            print("scape-emulate: ok " + json.dumps(emulator.status()), flush=True)
        except ValueError as error:
            print(f"scape-emulate: error {error}", flush=True)


def check_modes(args: argparse.Namespace) -> None:
    """With --control stdin the emulator runs until quit and reports when asked (status):
    --duration and --status-every do not apply."""
    if args.control == "stdin":
        arguments.refuse_in_mode("--control stdin (it runs until quit, status on request)",
                                 {"--duration": args.duration or None,
                                  "--status-every": args.status_every or None})


@command("scape-emulate")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from scape.can.emulator import EmulatedNuFingers, Fault, RobotDynamics
    from scape.can.motor_config import ACTUATOR_NAMES, MotorConfigError
    from scape.input_files import read_motor_map

    try:
        check_modes(args)
        config = read_motor_map(args.motors)
        faults = [Fault.parse(f, ACTUATOR_NAMES) for f in args.fault]
    except (MotorConfigError, ValueError) as error:
        print(f"scape-emulate: {error}", file=sys.stderr)
        return 2
    dynamics = RobotDynamics(latency=args.latency, backlash=args.backlash, friction=args.friction,
                             torque_limit=args.torque_limit, encoder_resolution=args.encoder_resolution,
                             joint_noise=args.joint_noise, object_noise=args.object_noise)
    try:
        emulator = EmulatedNuFingers(config, interface=args.can, dynamics=dynamics, faults=faults,
                                     sensor_rate_hz=args.sensor_rate, physics_dt=args.physics_dt, seed=args.seed,
                                     object_angle=args.object_angle, max_lag=args.max_lag,
                                     poll_interval=args.poll_interval)
    except (RuntimeError, ValueError) as error:
        print(f"scape-emulate: cannot open SocketCAN bus {args.can}: {error}", file=sys.stderr)
        return 2
    stop = {"flag": False, "signal": None}

    def on_signal(signum, frame):  # noqa: ARG001
        stop["flag"], stop["signal"] = True, signum
        if args.control == "stdin":
            raise SystemExit(0)  # leave the blocking read of stdin

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    emulator.start()
    print(f"scape-emulate: NuFingers on {args.can} (motors {', '.join(hex(i) for i in config.motor_ids)}, "
          f"sensor board 0x{config.bus.joints_id:03x}/0x{config.bus.object_id:03x} at {emulator.sensor_rate_hz:g} Hz), "
          f"{len(faults)} fault(s)", flush=True)
    t0 = time.monotonic()
    last = t0
    try:
        if args.control == "stdin":
            try:
                serve(emulator, args)
            except SystemExit:     # a signal left the blocking read
                pass
        while not stop["flag"] and args.control == "none" and (args.duration <= 0 or time.monotonic() - t0 < args.duration):
            time.sleep(0.05)
            if args.status_every > 0 and time.monotonic() - last >= args.status_every:
                last = time.monotonic()
                print(f"scape-emulate: {emulator.status()}", flush=True)
    finally:
        emulator.stop()
        print(f"scape-emulate: done {emulator.status()}", flush=True)
    if stop["signal"] is not None:
        print(f"scape-emulate: stopped by {signal.Signals(stop['signal']).name}", file=sys.stderr)
        return exit_status(stop["signal"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
