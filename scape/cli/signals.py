"""Ctrl-C (SIGINT) and SIGTERM for every ``scape-*`` command (docs/commands.md).

``command(PROG)`` wraps a command's ``main``: SIGTERM raises ``Terminated`` (a KeyboardInterrupt,
so the ``finally`` blocks and the handlers a command has for Ctrl-C run for both), and a stop that
the command does not handle itself ends in one line, ``PROG: interrupted (SIGINT)``, exit status
130 (SIGINT) or 143 (SIGTERM), no traceback. ``write_atomic`` writes a file so that a stop never
leaves it half-written: the old content or the new one, nothing between.
"""
from __future__ import annotations

import functools
import os
import signal
import sys
from pathlib import Path
from typing import Callable


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as Python raises KeyboardInterrupt for SIGINT."""


def _raise_terminated(signum: int, frame: object) -> None:  # noqa: ARG001
    raise Terminated


def signal_name(stop: BaseException) -> str:
    return "SIGTERM" if isinstance(stop, Terminated) else "SIGINT"


def exit_status(stop: BaseException | int) -> int:
    """130 for SIGINT, 143 for SIGTERM (128 + the signal's number, as a shell reports it)."""
    if isinstance(stop, int):
        return 128 + stop
    return 128 + (signal.SIGTERM if isinstance(stop, Terminated) else signal.SIGINT)


def _quiet_stop(signum: int, frame: object) -> None:  # noqa: ARG001
    sys.stderr.write(f"{_started_as()}: interrupted ({signal.Signals(signum).name})\n")
    sys.stderr.flush()
    os._exit(128 + signum)       # nothing is written while the package loads


def _started_as() -> str:
    """The command's name: the script's (scape-train), or the module's for ``python -m``."""
    argv = getattr(sys, "orig_argv", [])
    if "-m" in argv[:-1]:
        return argv[argv.index("-m") + 1]
    return os.path.basename(sys.argv[0]) if sys.argv else "scape"


def quiet_start() -> None:
    """In a command started from the shell (a ``scape-*`` script or ``python -m``), before the
    package's heavy imports: a signal while it loads ends it at once with the one line and
    130 / 143 instead of a traceback out of an import. ``command`` takes over when main starts.
    Anywhere else (a library user, pytest, a Ray worker) it does nothing."""
    argv0 = sys.argv[0] if sys.argv else ""
    if not (os.path.basename(argv0).startswith("scape-") or argv0 == "-m") or not _main_thread():
        return
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) in (signal.default_int_handler, signal.SIG_DFL):
            signal.signal(signum, _quiet_stop)


def command(prog: str) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Decorate a command's ``main(argv) -> int`` with the signal rules above."""
    def decorate(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def run(argv: list[str] | None = None) -> int:
            in_main_thread = _main_thread()
            previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
            if in_main_thread and signal.getsignal(signal.SIGINT) is _quiet_stop:
                signal.signal(signal.SIGINT, signal.default_int_handler)
            try:
                return main(argv)
            except SystemExit as done:       # the parser's errors and --help, as a status
                if done.code is None or isinstance(done.code, int):
                    return done.code or 0
                raise
            except KeyboardInterrupt as stop:
                print(f"{prog}: interrupted ({signal_name(stop)})", file=sys.stderr)
                return exit_status(stop)
            finally:
                if in_main_thread:
                    signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is _quiet_stop
                                  else previous)
        return run
    return decorate


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file beside it and one rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
