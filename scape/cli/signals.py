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


def command(prog: str) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Decorate a command's ``main(argv) -> int`` with the signal rules above."""
    def decorate(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def run(argv: list[str] | None = None) -> int:
            in_main_thread = _main_thread()
            previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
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
                    signal.signal(signal.SIGTERM, previous)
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
