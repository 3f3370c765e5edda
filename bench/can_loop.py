"""Benchmark: the C++ hardware loop with four MIT motors and the sensor board.

    PYTHONPATH=. python bench/can_loop.py [--seconds 10] [--rate 500] [--transport auto|loopback|vcan|both]
                                          [--can vcan0] [--motors FILE] [--json FILE]

Both transports run the same C++ loop (CanBackend, StiffnessController, RealtimeLoop) against the
C++ robot stand-in (four MIT motors driving the MuJoCo NuFingers through the series springs, and the
sensor board, on its own thread paced to real time). ``vcan``: on a SocketCAN bus (vcan0), the
robot in a ``scape-emulate`` process of its own. ``loopback``: on the in-process loopback bus, the
robot in this process: the loop's timing where there is no SocketCAN. ``auto``: vcan where the
kernel has it, else loopback.

Reported per run: achieved rate, period jitter |period - nominal| p50/p99/max (10 us histogram bins;
max exact), deadline misses, bus load as a fraction of 1 Mbit/s (frames counted by the host,
worst-case bit stuffing: 135 bits per 8-byte frame, 115 per 6-byte) and the ratio of the achieved
rate to the bus's physical limit (4 commands + 4 replies + 1 joint frame + 1/5 object frame per
cycle: about 808 Hz). The default run is 10 s; ``--seconds 60`` is the acceptance run.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BITS_8, BITS_6 = 135, 115
BITRATE = 1_000_000
CYCLE_BITS = 9 * BITS_8 + 0.2 * BITS_6
PHYSICAL_LIMIT_HZ = BITRATE / CYCLE_BITS


def histogram_percentile(hist: np.ndarray, bin_ns: float, nominal_ns: float, q: float) -> float:
    """q-quantile of |period - nominal| (ns) from the period histogram; NaN where the histogram's range
    (bins x bin width, 10 ms) does not reach well beyond the nominal period (<= 100 Hz): longer periods
    all fall into its last bin, so the quantiles would be meaningless."""
    if 1.5 * nominal_ns > len(hist) * bin_ns:
        return math.nan
    centres = (np.arange(len(hist)) + 0.5) * bin_ns
    dev = np.abs(centres - nominal_ns)
    order = np.argsort(dev, kind="stable")
    counts = hist[order].astype(np.float64)
    total = counts.sum()
    if total <= 0:
        return math.nan
    idx = int(np.searchsorted(np.cumsum(counts), q * total))
    return float(dev[order][min(idx, len(order) - 1)])


def summarise(name: str, stats: dict, telemetry: dict, seconds: float, rate: float) -> dict:
    cycles = stats["cycles"]
    achieved = 1e9 * (cycles - 1) / stats["period_sum_ns"] if stats["period_sum_ns"] > 0 else 0.0
    nominal = float(stats["period_ns"])
    hist = np.asarray(stats["period_histogram"])
    jitter_max = max(abs(stats["period_max_ns"] - nominal), abs(nominal - stats["period_min_ns"])) if cycles > 1 else math.nan
    n_object = min(stats["rx_frames"], cycles // 5)
    frames = stats["tx_frames"] + stats["rx_frames"]
    bits = (frames - n_object) * BITS_8 + n_object * BITS_6
    elapsed = stats["period_sum_ns"] * 1e-9
    return {
        "transport": name, "rate_hz": rate, "seconds": round(elapsed, 2), "cycles": cycles,
        "achieved_hz": round(achieved, 2),
        "jitter_p50_us": round(histogram_percentile(hist, stats["period_bin_ns"], nominal, 0.50) / 1e3, 1),
        "jitter_p99_us": round(histogram_percentile(hist, stats["period_bin_ns"], nominal, 0.99) / 1e3, 1),
        "jitter_max_us": round(jitter_max / 1e3, 1),
        "deadline_misses": stats["deadline_misses"],
        "miss_fraction": stats["deadline_misses"] / max(1, cycles),
        "frames_per_cycle": round(frames / max(1, cycles), 2),
        "bus_load": round(bits / elapsed / BITRATE, 3) if elapsed > 0 else 0.0,
        "ratio_to_physical_limit": round(achieved / PHYSICAL_LIMIT_HZ, 3),
        "state": telemetry["state"], "fault": telemetry["fault"], "fault_motor": telemetry["fault_motor"],
        "replies_lost": telemetry["replies_lost"], "rx_dropped": stats["rx_dropped"],
        "realtime": stats["realtime_scheduling"], "realtime_warning": stats["realtime_warning"],
        "compute_max_us": round(stats["compute_max_ns"] / 1e3, 1),
        "wake_latency_max_us": round(stats["wake_latency_max_ns"] / 1e3, 1),
    }


def drive(loop, seconds: float, setpoint, startup_s: float) -> dict:
    """Start, wait for running, hold the set-point for `seconds` (refreshed so the watchdog stays off)."""
    x_d, k, k_lim = setpoint
    loop.set_setpoint(x_d, k, k_lim)
    loop.start()
    t0 = time.monotonic()
    while loop.telemetry()["state"] in ("idle", "starting") and time.monotonic() - t0 < startup_s:
        time.sleep(0.01)
    t_run = time.monotonic()
    while time.monotonic() - t_run < seconds and loop.telemetry()["state"] == "running":
        loop.set_setpoint(x_d, k, k_lim)
        time.sleep(0.1)
    telemetry = loop.telemetry()
    loop.stop()
    return telemetry


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--rate", type=float, nargs="+", default=[500.0], help="loop rate(s) (Hz)")
    p.add_argument("--transport", choices=("auto", "loopback", "vcan", "both"), default="auto")
    p.add_argument("--can", default="vcan0")
    p.add_argument("--motors", default=None, help="motor map (default hardware/nufingers/motors.yaml)")
    p.add_argument("--physics-dt", default="0.002", help="the robot stand-in's physics step (s)")
    p.add_argument("--no-realtime", action="store_true")
    p.add_argument("--json", default=None, help="write the results here")
    args = p.parse_args(argv)

    from scape import _core
    from scape.can.motor_config import backend_config, load_motor_config
    from scape.can.emulator import EmulatedNuFingers
    from scape.tasks.nufingers.robot import nufingers_controller_config

    config = load_motor_config(args.motors)
    vcan_ok = _core.socketcan_available() and Path("/sys/class/net", args.can).exists()
    kinds = {"auto": ["vcan" if vcan_ok else "loopback"], "both": ["loopback", "vcan"]}.get(args.transport,
                                                                                           [args.transport])
    if "vcan" in kinds and not vcan_ok:
        print(f"can_loop: no SocketCAN interface {args.can} here", file=sys.stderr)
        return 2
    law = _core.ActionLaw(1.0)
    law.reset()
    setpoint = (list(np.asarray(law.setpoint)), 1.0, 1.0)
    results = []
    for kind in kinds:
        for rate in args.rate:
            bc = backend_config(config, rate_hz=rate)
            cc = nufingers_controller_config(1.0 / rate)
            realtime = not args.no_realtime
            emulator = None
            if kind == "loopback":
                bus = _core.LoopbackBus()
                robot = EmulatedNuFingers(config, bus=bus, sensor_rate_hz=rate, physics_dt=float(args.physics_dt))
                robot.start()
                loop = _core.HardwareLoop.loopback(bus, bc, cc, rate_hz=rate, realtime=realtime,
                                                   setpoint_timeout_s=config.loop.setpoint_timeout_s,
                                                   safe_k=config.loop.safe_k)
            else:
                # -P: scape as installed (or from PYTHONPATH), never the source tree in the working directory
                cmd = [sys.executable, "-P", "-m", "scape.cli.emulate",
                       "--can", args.can, "--sensor-rate", str(rate), "--physics-dt", args.physics_dt] + (["--motors", args.motors] if args.motors else [])
                emulator = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                line = emulator.stdout.readline()
                if "NuFingers on" not in line:
                    print(f"can_loop: the emulator did not start: {line}", file=sys.stderr)
                    return 2
                loop = _core.HardwareLoop(args.can, bc, cc, rate_hz=rate, realtime=realtime,
                                          setpoint_timeout_s=config.loop.setpoint_timeout_s, safe_k=config.loop.safe_k)
            telemetry = drive(loop, args.seconds, setpoint, config.loop.startup_timeout_s + 2.0)
            results.append(summarise(kind, loop.stats(), telemetry, args.seconds, rate))
            del loop
            if kind == "loopback":
                robot.stop()
            if emulator is not None:
                emulator.terminate()
                emulator.communicate(timeout=30)
    print(f"physical limit at 1 Mbit/s (worst-case stuffing, {CYCLE_BITS:.0f} bits per cycle): "
          f"{PHYSICAL_LIMIT_HZ:.0f} Hz")
    head = ("transport", "rate_hz", "seconds", "achieved_hz", "jitter_p50_us", "jitter_p99_us", "jitter_max_us",
            "deadline_misses", "miss_fraction", "bus_load", "ratio_to_physical_limit", "state", "fault")
    print(" | ".join(head))
    for r in results:
        print(" | ".join(f"{r[h]:.2e}" if h == "miss_fraction" else str(r[h]) for h in head))
    for r in results:
        if r["realtime_warning"]:
            print(f"note ({r['transport']}): {r['realtime_warning']}")
            break
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
