"""Checked command-line values, shared by every ``scape-*`` command (docs/commands.md).

Each checker is an argparse ``type``: it turns the text into a value or raises
``argparse.ArgumentTypeError`` with a short reason, which ``Parser`` prints as one line naming
the option (``scape-eval: error: argument --seed: ...``), exit status 2, before the command does
any work. Paths are checked the same way: a file or folder a command will write must be
creatable there (probed with a temporary file that is removed at once), an input must exist.
Every checker carries ``bad``: values it must refuse, which the tests feed to each option that
uses it.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable, NoReturn

SEED_LIMIT = 2 ** 32          # seeds are 0 <= seed < 2**32 (numpy's, MuJoCo's, the emulator's)
MAX_WORKERS = 64              # exploration workers of one run (the authors': 8)


class UsageError(ValueError):
    """A bad command line found after parsing; ``fail`` prints it as the parser does."""


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line, ``PROG: error: MESSAGE`` (exit 2), without
    the usage block; ``--help`` still shows it."""

    raise_errors = False

    def error(self, message: str) -> NoReturn:
        if self.raise_errors:
            raise UsageError(message)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def check_known(self, argv: list[str]) -> list[str]:
        """Parse ``argv`` for another command (scape-sweep checks scape-train's options): a bad
        value raises UsageError instead of exiting; returns what this parser does not know."""
        self.raise_errors = True
        try:
            return self.parse_known_args(argv)[1]
        finally:
            self.raise_errors = False


def fail(prog: str, error: Exception | str) -> int:
    """Print ``error`` as the one-line message of ``prog``; the exit status of bad input, 2."""
    print(f"{prog}: error: {error}", file=sys.stderr)
    return 2


def _checker(name: str, bad: list[str]) -> Callable:
    def named(function: Callable) -> Callable:
        function.__name__ = name       # argparse names the type in "invalid NAME value"
        function.bad = bad             # type: ignore[attr-defined]
        return function
    return named


# -- numbers -----------------------------------------------------------------------------------

def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


@_checker("seed", ["-1", str(SEED_LIMIT), "1.5", "x"])
def seed(text: str) -> int:
    """A seed, 0 <= seed < 2**32."""
    value = _whole(text)
    if not 0 <= value < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"a seed must be 0 <= seed < 2**32, got {value}")
    return value


def count(minimum: int = 1, maximum: int | None = None, what: str = "") -> Callable[[str], int]:
    """Whole numbers ``minimum <= n`` (``<= maximum`` when given); ``what`` says why the cap."""
    bad = [str(minimum - 1), "2.5", "x"] + ([str(maximum + 1)] if maximum is not None else [])

    @_checker("count", bad)
    def checked(text: str) -> int:
        value = _whole(text)
        if value < minimum or (maximum is not None and value > maximum):
            upper = f" and at most {maximum}{what}" if maximum is not None else ""
            raise argparse.ArgumentTypeError(f"must be at least {minimum}{upper}, got {value}")
        return value
    return checked


def cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:     # not Linux
        return os.cpu_count() or 1


def threads(text: str) -> int:
    """Torch threads: 1 to this machine's CPUs."""
    return count(1, cpus(), " (the CPUs of this machine)")(text)


threads.__name__ = "threads"
threads.bad = ["0", "-1", "100000", "x"]      # type: ignore[attr-defined]

workers = count(1, MAX_WORKERS, " per run")
workers.__name__ = "workers"


def number(low: float | None = None, high: float | None = None, low_open: bool = False,
           high_open: bool = False) -> Callable[[str], float]:
    """Finite floats within the given bounds (open or closed)."""
    bad = ["nan", "inf", "x"]
    if low is not None:
        bad.append(repr(low) if low_open else repr(low - 1.0))
    if high is not None:
        bad.append(repr(high) if high_open else repr(high + 1.0))

    @_checker("number", bad)
    def checked(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        too_low = low is not None and (value <= low if low_open else value < low)
        too_high = high is not None and (value >= high if high_open else value > high)
        if not math.isfinite(value) or too_low or too_high:
            raise argparse.ArgumentTypeError(
                f"must be a finite number{_interval(low, high, low_open, high_open)}, got {text!r}")
        return value
    return checked


def held_stiffness(*words: str) -> Callable[[str], str | float]:
    """A held stiffness: one of ``words`` or a fraction K of k_max, 0 < K <= 1."""
    fraction = number(0.0, 1.0, low_open=True)
    named = ", ".join(words)

    @_checker("stiffness", ["", "x", "0", "1.5", "nan"])
    def checked(text: str) -> str | float:
        if text in words:
            return text
        try:
            return fraction(text)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"must be {named} or a number in (0, 1], got "
                                             f"{text!r}") from None
    return checked


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    if low is None and high is None:
        return ""
    if high is None:
        return f" {'>' if low_open else '>='} {low:g}"
    if low is None:
        return f" {'<' if high_open else '<='} {high:g}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


positive = number(0.0, low_open=True)
positive.__name__ = "positive number"
non_negative = number(0.0)
non_negative.__name__ = "number >= 0"
finite = number()
finite.__name__ = "finite number"


def check_seeds(option: str, first: int, n: int) -> None:
    """Seeds first .. first + n - 1 must all be valid (commands seed episode i with first + i)."""
    if first + n > SEED_LIMIT:
        raise UsageError(f"{option} {first} with {n} episodes runs past the last seed 2**32 - 1")


# -- paths -------------------------------------------------------------------------------------

def nearest_existing(path: Path) -> Path:
    """``path`` or the nearest folder above it that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists():
        path = path.parent
    return path


def _probe(folder: Path) -> None:
    """Create and remove a temporary file in ``folder``: the honest test of writing there."""
    try:
        fd, name = tempfile.mkstemp(prefix=".scape-probe-", dir=folder)
    except OSError as error:
        raise argparse.ArgumentTypeError(f"cannot write in {folder} ({error.strerror})") from None
    os.close(fd)
    os.unlink(name)


def _creatable(path: Path, missing_folders: bool) -> None:
    """``path``'s folder can hold a new entry; with ``missing_folders`` the folders up to it may
    still be missing (the command makes them)."""
    folder = path.parent
    if not missing_folders and not folder.is_dir():
        raise argparse.ArgumentTypeError(f"folder {folder} does not exist" if not folder.exists()
                                         else f"{folder} is not a folder")
    existing = nearest_existing(folder)
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{existing} is a file, not a folder")
    _probe(existing)


@_checker("output file", ["", ".", "/proc/x/out.dat", "/proc/out.dat", "/dev/null/out.dat"])
def output_file(text: str) -> Path:
    """A file the command writes: not a folder, in a writable folder that exists."""
    return _output_file(text, missing_folders=False)


@_checker("output file", ["", ".", "/proc/x/out.dat", "/proc/out.dat", "/dev/null/out.dat"])
def output_file_in_new_folder(text: str) -> Path:
    """A file the command writes, making the folders above it when they are missing."""
    return _output_file(text, missing_folders=True)


def _output_file(text: str, missing_folders: bool) -> Path:
    if not text:
        raise argparse.ArgumentTypeError("expected a file name, got ''")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"{path} exists and is not writable")
    _creatable(path, missing_folders)
    return path


@_checker("output folder", ["", "/proc/x", "/dev/null/x"])
def output_dir(text: str) -> Path:
    """A folder the command writes into (made, with the folders above it, when missing)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a folder name, got ''")
    path = Path(text)
    if path.exists():
        if not path.is_dir():
            raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
        _probe(path)
    else:
        _creatable(path, missing_folders=True)
    return path


@_checker("input file", ["", ".", "/nonexistent/in.dat"])
def input_file(text: str) -> Path:
    """A file the command reads: it exists and is readable."""
    path = Path(text)
    if not text or not path.exists():
        raise argparse.ArgumentTypeError(f"no such file {text!r}")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{path} is not readable")
    return path


@_checker("input folder", ["", "/nonexistent/run"])
def input_dir(text: str) -> Path:
    """A folder the command reads."""
    path = Path(text)
    if not text or not path.exists():
        raise argparse.ArgumentTypeError(f"no such folder {text!r}")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
    return path


def policy(text: str) -> str:
    """A policy file, or a built-in ``scripted:NAME`` policy (scape-deploy, scape-transfer)."""
    if text.startswith("scripted:"):
        return text
    return str(input_file(text))


policy.__name__ = "policy"
policy.bad = input_file.bad                   # type: ignore[attr-defined]


def refuse_existing(option: str, path: Path | None, force: bool) -> None:
    """No overwriting without asking: an existing file at ``path`` needs ``--force``."""
    if path is not None and path.exists() and not force:
        raise UsageError(f"{option} {path} exists; remove it, choose another path, or add --force "
                         "to replace it")


def refuse_in_mode(mode: str, given: dict[str, object]) -> None:
    """Options that do not apply in ``mode`` (given: option -> value, None when not given)."""
    used = [option for option, value in given.items() if value not in (None, False)]
    if used:
        raise UsageError(f"{', '.join(used)} do{'es' if len(used) == 1 else ''} not apply with "
                         f"{mode}")


# -- structured text ---------------------------------------------------------------------------

@_checker("KEY=VALUE", ["novalue", "=1"])
def key_value(text: str) -> str:
    """A ``KEY=VALUE`` item (``--env-kwargs``); the key and value are checked against the env."""
    key, sep, _ = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return text


@_checker("NAME:OPTIONS", ["no-colon", ":--paper", "bad name:x"])
def variant(text: str) -> str:
    """A ``NAME:OPTIONS`` sweep variant (scape-sweep ``--variants``); the options are checked as
    scape-train's before Ray starts."""
    from scape.sweep.trials import SweepError, parse_variant

    try:
        parse_variant(text)
    except SweepError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("--variants ")) from None
    return text
