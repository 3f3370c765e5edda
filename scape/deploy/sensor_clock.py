"""The robot's clock, counted from the sensor board's joint frames on the bus."""
from __future__ import annotations

import socket
import struct


class SensorClock:
    """The robot's time from the sensor board's joint frames: a raw CAN socket of its own that
    receives only the joint frame id; ``time()`` = frames counted / sensor rate. The board sends one
    joint frame per sensor period of its clock (an emulator: of its simulated clock)."""

    def __init__(self, interface: str, joints_id: int, rate_hz: float):
        self.sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        self.sock.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, struct.pack("=II", joints_id, 0x7FF))
        self.sock.bind((interface,))
        self.sock.setblocking(False)
        self.period = 1.0 / rate_hz
        self.frames = 0

    def time(self) -> float:
        """Drain the socket; the robot's time (s) since this clock was opened."""
        while True:
            try:
                self.sock.recv(16)
            except (BlockingIOError, InterruptedError):
                break
            self.frames += 1
        return self.frames * self.period

    def close(self) -> None:
        self.sock.close()


# With --policy-clock sensor a run also ends after this many times --duration of real time (an
# emulated robot far slower than real time would otherwise keep the run going for ever).
SENSOR_CLOCK_WALL_FACTOR = 10.0
CLOCK_EPS = 1e-6  # s: frame counts x period against sums of POLICY_DT (rounding)
