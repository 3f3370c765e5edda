"""Bus logs in candump format (``(1700000000.123456) vcan0 001#FFFFFFFFFFFFFFFC``) through python-can,
and the audit of such a log against the motor map: every command inside the limits."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from scape.can import frames
from scape.can.motor_config import MotorConfig


def grow_receive_buffer(bus, size: int = 8 << 20) -> None:
    """A large kernel receive queue for a SocketCAN bus (SO_RCVBUFFORCE where permitted, else up to
    the system's limit): a reader that falls behind then loses no frames, it only writes them late."""
    import socket

    sock = getattr(bus, "socket", None)
    if sock is None:
        return
    try:
        sock.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33), size)
    except OSError:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)


class BusLogger:
    """Records every frame on a bus to a candump file (a second socket on the same interface)."""

    def __init__(self, interface: str, path: str | Path, *, bustype: str = "socketcan"):
        import can

        self.path = Path(path)
        self.interface = interface
        self.bus = can.Bus(interface=bustype, channel=interface, receive_own_messages=False)
        grow_receive_buffer(self.bus)
        self.writer = can.CanutilsLogWriter(str(self.path), channel=interface)
        self.notifier = can.Notifier(self.bus, [self.writer], timeout=0.05)

    def close(self) -> None:
        """Stops recording after writing every frame still queued on the socket (a slow machine's
        reader can lag the bus by many frames)."""
        import can

        self.notifier.stop(timeout=1.0)  # also stops (flushes and closes) the writer
        msg = self.bus.recv(timeout=0.0)
        if msg is not None:
            tail = can.CanutilsLogWriter(str(self.path), channel=self.interface, append=True)
            while msg is not None:
                tail.on_message_received(msg)
                msg = self.bus.recv(timeout=0.0)
            tail.stop()
        self.bus.shutdown()


def read_log(path: str | Path):
    import can

    return list(can.CanutilsLogReader(str(path)))


@dataclass
class AuditReport:
    commands: int = 0
    specials: dict = field(default_factory=dict)
    replies: int = 0
    sensor_frames: int = 0
    violations: list = field(default_factory=list)
    first_exit_time: float | None = None
    commands_after_exit: int = 0

    @property
    def ok(self) -> bool:
        return not self.violations


def audit_log(path: str | Path, config: MotorConfig, *, tolerance_steps: float = 1.0) -> AuditReport:
    """Decode every frame of a candump log independently of the C++ code and check each MIT command:
    position inside the motor's calibrated range, kp and kd not above the configured gains, no
    velocity or feed-forward torque beyond the loop's limits; and that no torque command follows
    an exit-motor-mode on that motor."""
    report = AuditReport()
    by_id = {m.can_id: m for m in config.motors}
    exited: set[int] = set()
    for msg in read_log(path):
        data = bytes(msg.data)
        if msg.arbitration_id == config.bus.host_id:
            report.replies += 1
            continue
        if msg.arbitration_id in (config.bus.joints_id, config.bus.object_id):
            report.sensor_frames += 1
            continue
        motor = by_id.get(msg.arbitration_id)
        if motor is None:
            report.violations.append(f"{msg.timestamp:.6f}: unknown id 0x{msg.arbitration_id:03X}")
            continue
        kind = frames.special_kind(data)
        if kind is not None:
            name = frames.SPECIAL_NAMES[kind]
            report.specials[name] = report.specials.get(name, 0) + 1
            if kind == frames.EXIT_MOTOR_MODE:
                exited.add(motor.can_id)
                if report.first_exit_time is None:
                    report.first_exit_time = msg.timestamp
            elif kind == frames.ENTER_MOTOR_MODE:
                exited.discard(motor.can_id)
            continue
        cmd = frames.decode_command(data, motor.model.ranges())
        if cmd is None:
            report.violations.append(f"{msg.timestamp:.6f}: {motor.name} malformed command {data.hex()}")
            continue
        report.commands += 1
        r = motor.model.ranges()
        step = {f: (r[f][1] - r[f][0]) / ((1 << b) - 1) for f, b in
                (("position", 16), ("velocity", 12), ("kp", 12), ("kd", 12), ("torque", 12))}
        tol = {f: tolerance_steps * s for f, s in step.items()}
        where = f"{msg.timestamp:.6f}: {motor.name}"
        lo, hi = motor.motor_limits
        if not lo - tol["position"] <= cmd.position <= hi + tol["position"]:
            report.violations.append(f"{where} position {cmd.position:.4f} outside [{lo}, {hi}]")
        if cmd.kp > motor.kp + tol["kp"]:
            report.violations.append(f"{where} kp {cmd.kp:.3f} above {motor.kp}")
        if cmd.kd > motor.kd + tol["kd"]:
            report.violations.append(f"{where} kd {cmd.kd:.4f} above {motor.kd}")
        if abs(cmd.velocity) > tol["velocity"] + 1e-12:
            report.violations.append(f"{where} velocity {cmd.velocity:.3f} (the position loop sends 0)")
        if abs(cmd.torque) > config.loop.max_torque_feedforward + tol["torque"]:
            report.violations.append(f"{where} feed-forward torque {cmd.torque:.3f} above "
                                     f"{config.loop.max_torque_feedforward}")
        if motor.can_id in exited and cmd.kp > tol["kp"]:
            report.commands_after_exit += 1
            report.violations.append(f"{where} torque command after exit-motor-mode")
    return report
