"""Bus logs in candump format (``(1700000000.123456) vcan0 001#FFFFFFFFFFFFFFFC``) through python-can,
and the audit of such a log against the motor map: every command inside the limits, each frame
decoded by its motor's protocol (scape.can.motor_protocols)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from scape.can.motor_config import MotorConfig
from scape.can.motor_protocols import protocol_of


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
    protocol_state: dict = field(default_factory=dict)  # per motor, what a protocol tracks (ODrive gains)

    @property
    def ok(self) -> bool:
        return not self.violations


def audit_log(path: str | Path, config: MotorConfig, *, tolerance_steps: float = 1.0) -> AuditReport:
    """Decode every frame of a candump log independently of the C++ code and check each command with
    its motor's protocol: position inside the motor's calibrated range, gains not above the
    configured ones, no velocity or feed-forward torque beyond the loop's limits; and that no torque
    command follows a disable (exit motor mode, idle axis) on that motor. Frames on an id no motor
    and no sensor uses are violations."""
    report = AuditReport()
    commands, reports = {}, set()
    for m in config.motors:
        protocol = protocol_of(m)
        for i in protocol.listen_ids(m):
            commands[i] = (protocol, m)
        reports |= protocol.report_ids(m, config.bus)
    exited: set[int] = set()
    for msg in read_log(path):
        if msg.arbitration_id in reports:
            report.replies += 1
            continue
        if msg.arbitration_id in (config.bus.joints_id, config.bus.object_id):
            report.sensor_frames += 1
            continue
        owner = commands.get(msg.arbitration_id)
        if owner is None:
            report.violations.append(f"{msg.timestamp:.6f}: unknown id 0x{msg.arbitration_id:03X}")
            continue
        protocol, motor = owner
        protocol.audit(msg, motor, config, report, exited, tolerance_steps)
    return report
