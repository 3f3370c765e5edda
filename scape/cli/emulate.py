"""scape-emulate: the NuFingers robot in software on a CAN bus (four MIT motors + sensor board).

    scape-emulate --can vcan0 [--latency 0.0005] [--backlash 0.002] [--friction 0.05]
                  [--fault drop:T2_L@2.0] [--fault silence@5] [--duration 30] [--control stdin]

With ``--control stdin`` one emulator serves many runs: it reads one command per line on stdin and
answers each with one line ``scape-emulate: ok {JSON status}`` (or ``scape-emulate: error ...``):
``reset [SPEC ...]`` (home posture, motors off, fault clock stopped until the next
enter-motor-mode, counters zero, the given faults replace the old ones), ``status``, ``quit``.
End of input also ends it.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scape-emulate", description=__doc__.split("\n\n")[0])
    p.add_argument("--can", required=True, help="SocketCAN interface, e.g. vcan0")
    p.add_argument("--interface", default="socketcan", help="python-can interface (default socketcan)")
    p.add_argument("--motors", default=None, help="motor map (default hardware/nufingers/motors.yaml)")
    p.add_argument("--sensor-rate", type=float, default=None, help="joint frames per second (default: the board's bus.sensor_board.rate_hz in the motor map)")
    p.add_argument("--latency", type=float, default=0.0, help="reply latency (s)")
    p.add_argument("--backlash", type=float, default=0.0, help="backlash between rotor and pulley (rad)")
    p.add_argument("--friction", type=float, default=0.0, help="Coulomb friction on the rotor (N m)")
    p.add_argument("--object-angle", type=float, default=0.0, help="initial object angle (rad)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="KIND[:MOTOR][=VALUE][@START[+DURATION]]; KIND: drop, delay (VALUE s), corrupt, "
                        "error (VALUE = code), silence, sensor-silence; START s after enter-motor-mode")
    p.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds (0: run until killed)")
    p.add_argument("--status-every", type=float, default=0.0, help="print status every N s (0: never)")
    p.add_argument("--physics-dt", type=float, default=0.002, help="physics step (s)")
    p.add_argument("--max-lag", type=float, default=0.02,
                   help="s the physics may fall behind real time before its simulated clock slows down instead")
    p.add_argument("--seed", type=int, default=0)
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


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import can

    from scape.can.emulator import Emulator, Fault, MotorEffects, SocketCanLink
    from scape.can.motor_config import ACTUATOR_NAMES, MotorConfigError, load_motor_config

    try:
        config = load_motor_config(args.motors)
        faults = [Fault.parse(f, ACTUATOR_NAMES) for f in args.fault]
    except (MotorConfigError, ValueError) as error:
        print(f"scape-emulate: {error}", file=sys.stderr)
        return 2
    try:
        # SocketCAN: a raw socket of the emulator's own (no per-frame python-can objects: cheaper
        # where the CPU is slow); any other python-can interface through python-can.
        if args.interface == "socketcan":
            bus = SocketCanLink(args.can)
        else:
            bus = can.Bus(interface=args.interface, channel=args.can, receive_own_messages=False)
    except (OSError, can.CanError, ValueError) as error:
        print(f"scape-emulate: cannot open {args.interface} bus {args.can}: {error}", file=sys.stderr)
        return 2
    effects = MotorEffects(latency=args.latency, backlash=args.backlash, coulomb_friction=args.friction)
    emulator = Emulator(bus, config, effects=effects, faults=faults, sensor_rate_hz=args.sensor_rate,
                        seed=args.seed, object_angle=args.object_angle,
                        physics_dt=args.physics_dt, max_lag=args.max_lag)
    stop = {"flag": False}

    def on_signal(signum, frame):  # noqa: ARG001
        stop["flag"] = True
        if args.control == "stdin":
            raise SystemExit(0)  # leave the blocking read of stdin

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    emulator.start()
    print(f"scape-emulate: NuFingers on {args.can} (motors {', '.join(hex(i) for i in config.motor_ids)}, "
          f"sensor board 0x{config.bus.joints_id:03x}/0x{config.bus.object_id:03x}), {len(faults)} fault(s)",
          flush=True)
    t0 = time.monotonic()
    last = t0
    try:
        if args.control == "stdin":
            serve(emulator, args)
        while not stop["flag"] and args.control == "none" and (args.duration <= 0 or time.monotonic() - t0 < args.duration):
            time.sleep(0.05)
            if args.status_every > 0 and time.monotonic() - last >= args.status_every:
                last = time.monotonic()
                print(f"scape-emulate: {emulator.status()}", flush=True)
    finally:
        emulator.stop()
        print(f"scape-emulate: done {emulator.status()}", flush=True)
        bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
