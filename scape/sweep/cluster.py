"""Ray: an embedded local cluster or an existing one, and trials as Ray tasks.

``connect(None)`` starts a local cluster inside this process (``ray.init(address="local")``:
nothing to start by hand, gone when the sweep ends); ``connect(ADDRESS)`` joins an existing
cluster (``ray start --head`` on some machine; ``auto`` finds one started on this machine). Each
trial is one Ray task that asks for as many CPUs as the trial has workers (capped at the largest
node's CPUs, so an 8-worker trial still runs on a 2-core machine, alone). On a cluster of several
machines the sweep's output folder must be on a file system every node sees at the same path.

Joining a cluster, the sweep sets ``RAY_AUTH_MODE=token`` unless it is set: clusters that
``ray start`` makes (Ray 2.60) require a token, which Ray reads from ``RAY_AUTH_TOKEN`` or
``~/.ray/auth_token``; a cluster without token authentication accepts such a client as well.
"""
from __future__ import annotations

import logging
import os
import signal
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from scape.sweep.trials import SweepError


@dataclass(frozen=True)
class ClusterInfo:
    address: str               # "local" for the embedded cluster
    node_ips: list[str]
    cpus: int                  # all CPUs of the cluster
    largest_node_cpus: int


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast (one line) on an address nothing listens on, instead of Ray's long retries."""
    if address == "auto":
        return
    target = address.split("://", 1)[-1]
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise SweepError(f"--address {address}: expected HOST:PORT (or ray://HOST:PORT, auto)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise SweepError(f"--address {address}: no Ray cluster reachable there "
                         f"({error.strerror or error})") from None


@contextmanager
def _ctrl_c_held() -> Iterator[list[int]]:
    """Ctrl-C (SIGINT) noted instead of raised while Ray starts: a KeyboardInterrupt raised inside
    ``ray.init``, once its core worker has begun to start, can crash the interpreter. The list
    holds the signal if one came; the caller acts on it once Ray has started."""
    held: list[int] = []
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
        yield held
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        yield held
    finally:
        signal.signal(signal.SIGINT, previous)


def connect(address: str | None, num_cpus: int | None = None) -> ClusterInfo:
    if address is not None:
        _check_reachable(address)
        os.environ.setdefault("RAY_AUTH_MODE", "token")   # read when ray loads
    import ray

    sigterm = signal.getsignal(signal.SIGTERM)   # ray.init replaces it with a bare sys.exit
    try:
        with _ctrl_c_held() as held:
            if address is None:
                ray.init(address="local", num_cpus=num_cpus, include_dashboard=False,
                         logging_level=logging.WARNING, log_to_driver=False)
            else:
                ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise SweepError(f"cannot {'start' if address is None else 'join'} a Ray cluster"
                         f"{'' if address is None else ' at ' + address}: {first}") from None
    finally:
        if threading.current_thread() is threading.main_thread() and sigterm is not None:
            signal.signal(signal.SIGTERM, sigterm)
    if held:                       # Ctrl-C while Ray started: stop it, then deliver the signal
        shutdown()
        signal.raise_signal(held[0])
        raise KeyboardInterrupt    # where the restored handler does not raise
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    cpus = [int(n.get("Resources", {}).get("CPU", 0)) for n in nodes]
    return ClusterInfo(address or "local", sorted({str(n["NodeManagerAddress"]) for n in nodes}),
                       sum(cpus), max(cpus, default=0))


def shutdown() -> None:
    import ray

    if ray.is_initialized():
        ray.shutdown()


def submit(command, cpus: int):
    """Start one trial (``scape.sweep.trials.run_trial``) as a Ray task; returns its ObjectRef."""
    import ray

    from scape.sweep.trials import run_trial

    task = ray.remote(run_trial).options(num_cpus=cpus, max_retries=0,
                                          name=f"scape-trial {command.run_dir}")
    return task.remote(command)
