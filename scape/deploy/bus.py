"""Whether a SocketCAN interface can carry a deployment, checked before the bus is opened."""
from __future__ import annotations

from pathlib import Path


def bus_problem(interface: str) -> str | None:
    """Why the SocketCAN interface cannot be used, or None."""
    from scape import _core

    if not _core.socketcan_available():
        return ("this kernel has no SocketCAN (socket(AF_CAN) fails); run on a machine with CAN "
                "support, or use --sim")
    if not Path("/sys/class/net", interface).exists():
        return (f"no CAN interface {interface!r} (ip link show {interface}); for a virtual bus: "
                f"ip link add dev {interface} type vcan && ip link set up {interface}")
    return None
