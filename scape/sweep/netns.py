"""A private network namespace with only loopback up, for an embedded Ray cluster.

A plain ``ray.init()`` binds most of Ray's servers to all interfaces and looks up the machine's
own network address; on a shared machine (or CI) that may be unwanted or forbidden.
:func:`exec_in_loopback_namespace` runs a program in a new network namespace in which the only
interface is ``lo`` (brought up here), as ``unshare -n sh -c 'ip link set lo up; exec PROGRAM'``
does. Every process started afterwards (Ray's head, its workers, the trainers) inherits it, so
every server binds 127.0.0.1 and no packet leaves the machine. As root the namespace is created
directly; otherwise inside a new user namespace that maps the caller to root (``unshare -r -n``),
where the kernel allows unprivileged user namespaces.

:func:`interfaces` and :func:`listening_addresses` read ``/proc/self/net``, which shows the
calling process's namespace (``/sys/class/net`` does not: it shows the namespace that mounted it).
"""
from __future__ import annotations

import ctypes
import errno
import fcntl
import ipaddress
import os
import signal
import socket
import struct
from typing import NoReturn

CLONE_NEWUSER = 0x10000000
CLONE_NEWNET = 0x40000000
SIOCGIFFLAGS = 0x8913
SIOCSIFFLAGS = 0x8914
IFF_UP = 0x1
_TCP_LISTEN = "0A"


class NamespaceError(Exception):
    """The namespace could not be created (no permission, a threaded process): one-line message."""


def interfaces() -> list[str]:
    """Names of the network interfaces of the calling process's namespace."""
    with open("/proc/self/net/dev") as f:
        lines = f.read().splitlines()[2:]
    return sorted(line.split(":", 1)[0].strip() for line in lines if ":" in line)


def in_loopback_namespace() -> bool:
    return interfaces() == ["lo"]


def _decode(hex_address: str) -> str:
    """An address of /proc/net/tcp{,6} (host byte order, 32-bit words) as text."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(words))


def listening_addresses() -> list[str]:
    """``address:port`` of every listening TCP socket in the calling process's namespace."""
    found = []
    for name in ("/proc/self/net/tcp", "/proc/self/net/tcp6"):
        try:
            with open(name) as f:
                lines = f.read().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 3 and fields[3] == _TCP_LISTEN:
                address, port = fields[1].split(":")
                found.append(f"{_decode(address)}:{int(port, 16)}")
    return sorted(set(found))


def non_loopback_listeners() -> list[str]:
    """The listening sockets not bound to a loopback address (wildcards 0.0.0.0 / :: included)."""
    def loopback(address: str) -> bool:
        ip = ipaddress.ip_address(address.rsplit(":", 1)[0])
        mapped = getattr(ip, "ipv4_mapped", None)          # ::ffff:127.0.0.1 is loopback too
        return (mapped or ip).is_loopback

    return [a for a in listening_addresses() if not loopback(a)]


def _bring_loopback_up() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        request = struct.pack("16sH14x", b"lo", 0)
        flags = struct.unpack("16sH14x", fcntl.ioctl(s.fileno(), SIOCGIFFLAGS, request))[1]
        fcntl.ioctl(s.fileno(), SIOCSIFFLAGS, struct.pack("16sH14x", b"lo", flags | IFF_UP))


def _map_to_root(uid: int, gid: int) -> None:
    with open("/proc/self/setgroups", "w") as f:
        f.write("deny")
    with open("/proc/self/uid_map", "w") as f:
        f.write(f"0 {uid} 1")
    with open("/proc/self/gid_map", "w") as f:
        f.write(f"0 {gid} 1")


def _unshare_loopback() -> None:
    """Move the calling thread into a new network namespace and bring ``lo`` up there (without
    root: inside a new user namespace, which needs a single-threaded process)."""
    libc = ctypes.CDLL(None, use_errno=True)
    uid, gid = os.geteuid(), os.getegid()
    flags = CLONE_NEWNET if uid == 0 else CLONE_NEWUSER | CLONE_NEWNET
    if libc.unshare(flags) != 0:
        code = ctypes.get_errno()
        hint = "" if uid == 0 else " (run as root, or allow unprivileged user namespaces)"
        raise NamespaceError(f"cannot create a network namespace: {os.strerror(code)}{hint}")
    try:
        if uid != 0:
            _map_to_root(uid, gid)
        _bring_loopback_up()
    except OSError as error:
        raise NamespaceError("cannot bring up loopback in the new namespace: "
                             f"{os.strerror(error.errno or errno.EPERM)}") from None


def exec_in_loopback_namespace(program: list[str]) -> NoReturn:
    """Run ``program`` (argv, ``program[0]`` a path) in a new network namespace with only ``lo``,
    up, in place of this process; :class:`NamespaceError` if the namespace cannot be made.

    The namespace is entered by the calling (main) thread and kept across ``execv``, which ends
    every other thread, so the new program and everything it starts are inside it. Without root
    the user namespace needs a single-threaded process: a forked child enters it and runs the
    program while this process waits and exits with its status.
    """
    if os.geteuid() == 0:
        _unshare_loopback()
        os.execv(program[0], program)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:                                         # the child: single-threaded
        os.close(read_end)
        try:
            _unshare_loopback()
            os.close(write_end)
            os.execv(program[0], program)
        except (NamespaceError, OSError) as error:
            os.write(write_end, str(error).encode()[:500])
        os._exit(127)
    os.close(write_end)
    failure = os.read(read_end, 500).decode()
    os.close(read_end)
    signal.signal(signal.SIGINT, signal.SIG_IGN)         # Ctrl-C reaches the child's group
    _, status = os.waitpid(pid, 0)
    if failure:
        raise NamespaceError(failure)
    code = os.waitstatus_to_exitcode(status)
    os._exit(code if code >= 0 else 128 - code)        # killed by signal N: 128 + N, as a shell
