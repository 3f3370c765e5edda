"""The files a command reads because the user named them, each opened and checked here
(docs/commands.md, *Files*).

A run directory's files are read by ``scape.run_dir`` through the generic readers below (text,
JSON, CSV); the other inputs have one reader each: demonstration files (``read_demos``), exported
policies (``read_policy``), learner checkpoints (``read_checkpoint``), motor maps
(``read_motor_map``) and the pages ``scape-report --into`` edits (``read_marked_page``). Every
reader raises :class:`InputFileError` for a file it cannot use: one line naming the file and
what is wrong with it (missing, empty, not of its kind, truncated, written by another version,
made for another task). Commands print it as their error line, exit status 2, before they build
an env, make an output or start Ray.
"""
from __future__ import annotations

import csv
import io
import json
import os
import pickle
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class InputFileError(ValueError):
    """A file a command cannot use; the message is one line naming the file."""


def _size(path: Path) -> int:
    try:
        if not path.is_file():
            raise InputFileError(f"{path}: no such file" if not path.exists()
                                 else f"{path} is not a file")
        return path.stat().st_size
    except OSError as error:
        raise InputFileError(f"{path} cannot be read ({error.strerror or error})") from None


def read_bytes(path: str | os.PathLike, what: str) -> bytes:
    """The content of ``path``, a ``what`` (e.g. "a scape-eval --json file"); refused when missing,
    unreadable or empty."""
    path = Path(path)
    if _size(path) == 0:
        raise InputFileError(f"{path} is empty (expected {what})")
    try:
        return path.read_bytes()
    except OSError as error:
        raise InputFileError(f"{path} cannot be read ({error.strerror or error})") from None


def read_text(path: str | os.PathLike, what: str) -> str:
    """``read_bytes`` as UTF-8 text; a binary file is refused."""
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputFileError(f"{path} is not text (expected {what})") from None


def read_json_object(path: str | os.PathLike, what: str) -> dict[str, Any]:
    """A JSON object; a truncated, foreign or non-object file is refused."""
    text = read_text(path, what)
    try:
        data = json.loads(text)
    except ValueError:
        damage = "truncated or damaged" if text.lstrip().startswith("{") else "not JSON"
        raise InputFileError(f"{path} is {damage} (expected {what})") from None
    if not isinstance(data, dict):
        raise InputFileError(f"{path} holds a JSON {type(data).__name__}, not {what}")
    return data


def require_keys(path: str | os.PathLike, data: dict, keys: Iterable[str], what: str) -> None:
    """Refuse ``data`` (read from ``path``) without every one of ``keys``."""
    missing = [k for k in keys if k not in data]
    if missing:
        raise InputFileError(f"{path} is not {what} (no {', '.join(repr(k) for k in missing)})")


def check_format(path: str | os.PathLike, found: object, expected: object, what: str) -> None:
    """Refuse a file whose format or version field is not the one this toolkit writes."""
    if found != expected:
        raise InputFileError(f"{path} was written by another version ({found!r}, this toolkit "
                             f"reads {expected!r}): {what}")


def read_csv_rows(path: str | os.PathLike, what: str,
                  columns: Iterable[str]) -> list[dict[str, str]]:
    """The rows of a CSV log with at least ``columns`` in its header. A log grows while its
    writer runs: an incomplete last line is left out; an incomplete line before it is refused."""
    text = read_text(path, what)
    if "\n" not in text:
        raise InputFileError(f"{path} is truncated (its header line ends without a line break; "
                             f"expected {what})")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        header = reader.fieldnames or []
        missing = [c for c in columns if c not in header]
        if missing:
            raise InputFileError(f"{path} is not {what} (its header lacks "
                                 f"{', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''})")
        rows = list(reader)
    except csv.Error as error:
        raise InputFileError(f"{path} is damaged ({error})") from None
    for i, row in enumerate(rows):
        short, long = None in row.values(), None in row
        if i == len(rows) - 1 and (short or long or not text.endswith("\n")):
            return rows[:-1]          # the line its writer was writing
        if short or long:
            raise InputFileError(f"{path} line {i + 2} is damaged "
                                 f"({'too few' if short else 'too many'} values)")
    return rows


# -- the files of one kind each ----------------------------------------------------------------

def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """A learner checkpoint (``RUN/checkpoint.pt``), read as the trainer reads it; its tensors
    are mapped, not loaded, so the check costs little."""
    import torch

    from scape.learner.trainer import CHECKPOINT_FORMAT

    path = Path(path)
    what = "a scape-train checkpoint"
    if _size(path) == 0:
        raise InputFileError(f"{path} is empty (expected {what})")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except Exception:  # noqa: BLE001 - torch raises RuntimeError, pickle and zip errors, ...
        raise InputFileError(f"{path} is not {what} (not a torch file, or truncated)") from None
    if not isinstance(state, dict) or "format" not in state:
        raise InputFileError(f"{path} is not {what}")
    check_format(path, state["format"], CHECKPOINT_FORMAT, what)
    return state


class _Stub:
    """Any class a TorchScript archive's pickle names: its state is kept, nothing is imported."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.state: Any = None

    def __setstate__(self, state: Any) -> None:
        self.state = state


class _StateUnpickler(pickle.Unpickler):
    """Reads the objects of a TorchScript ``data.pkl`` as stubs and its tensors as None: the
    module's plain attributes (its ``metadata_json``) without torch and without running code."""

    def find_class(self, module: str, name: str) -> type:
        return _Stub

    def persistent_load(self, pid: Any) -> None:
        return None


POLICY = "a policy.pt written by scape-train"


def read_policy_metadata(path: str | os.PathLike, task: str | None = None) -> dict[str, Any]:
    """The metadata of an exported policy (``policy.pt``) read without loading torch, so that a
    bad policy costs a command no more than its ``--help``. With ``task`` (a task name), a policy
    of another task is refused; a policy of a registered task made for another version of it is
    refused."""
    from scape.tasks import TASKS, register_envs

    path = Path(path)
    if _size(path) == 0:
        raise InputFileError(f"{path} is empty, not a TorchScript file (expected {POLICY})")
    try:
        with zipfile.ZipFile(path) as archive:
            pickled = [n for n in archive.namelist() if n.endswith("/data.pkl")]
            if len(pickled) != 1:
                raise InputFileError(f"{path} is a zip archive but not a TorchScript file "
                                     f"(expected {POLICY})")
            top = _StateUnpickler(io.BytesIO(archive.read(pickled[0]))).load()
    except InputFileError:
        raise
    except Exception:  # noqa: BLE001 - zip and pickle errors of a foreign or truncated file
        raise InputFileError(f"{path} is not a TorchScript file (expected {POLICY}; truncated or "
                             "another kind of file)") from None
    state = top.state if isinstance(top, _Stub) else None
    try:
        meta = json.loads(state["metadata_json"])
    except (TypeError, KeyError, ValueError):
        raise InputFileError(f"{path} is TorchScript but not a SCAPE policy (no JSON "
                             f"metadata_json; expected {POLICY})") from None
    if not isinstance(meta, dict):
        raise InputFileError(f"{path}: its metadata_json is not a JSON object ({POLICY})")
    require_keys(path, meta, ("obs_dim", "action_dim"), "a SCAPE policy (its metadata lacks them)")
    if "env" not in meta and "env_id" not in meta:
        raise InputFileError(f"{path} is not a SCAPE policy (its metadata names no env)")
    register_envs()
    if task is not None and meta.get("env") != task:
        raise InputFileError(f"{path} is a policy for env '{meta.get('env', meta.get('env_id'))}'"
                             f", not '{task}'")
    known = TASKS.get(str(meta.get("env")))
    if known is not None and "env_version" in meta and meta["env_version"] != known.version:
        raise InputFileError(f"{path} is a policy for version {meta['env_version']!r} of env "
                             f"'{known.name}', this toolkit has {known.version!r}; train it again")
    return meta


def read_policy(path: str | os.PathLike, task: str | None = None) -> tuple[Any, dict[str, Any]]:
    """An exported policy: (the TorchScript module, its metadata), checked as
    ``read_policy_metadata`` checks it, then loaded by ``scape.learner.export.load_policy``."""
    from scape.learner.export import PolicyLoadError, load_policy

    read_policy_metadata(path, task)
    try:
        return load_policy(path)
    except PolicyLoadError as error:
        raise InputFileError(str(error)) from None


def _env_version(task: Any) -> Any:
    """The ``env_version`` of a task's env class (written into its demonstration files), without
    building the env; None where the task registers no class."""
    from scape.tasks.env_options import env_class

    return getattr(env_class(task), "env_version", None)


def _same_env_class(recorded: str, wanted: str) -> bool:
    """Whether two Gymnasium ids make the same env class (the NuFingers tasks share one, told
    apart by their env options, which ``load_for_training`` checks)."""
    import gymnasium

    if recorded == wanted:
        return True
    try:
        return gymnasium.spec(recorded).entry_point == gymnasium.spec(wanted).entry_point
    except gymnasium.error.Error:
        return False


def read_demos(path: str | os.PathLike, task: Any, env_kwargs: dict[str, Any] | None = None,
               held_stiffness: float | str | None = None, episodes: int | None = None,
               uncertainties: bool = False) -> dict:
    """A demonstration file (``.npz`` of ``scape.demos``) for ``task`` (a ``scape.tasks.Task``):
    refused when it is not one, was written by another version of the format or of the env,
    was recorded for another task or with other env options (``env_kwargs``: the run's), at
    another held stiffness (``"found"``: not at a found one), without the env's uncertainties
    where ``uncertainties`` asks for them, or holds fewer than ``episodes``.
    Returns the demonstrations as the learner's buffer lays them out (``scape.learner.demo_data.load_for_training``)."""
    from scape.demos.schema import FORMAT_VERSION, read_demo_metadata
    from scape.learner.demo_data import DemoError, load_for_training
    from scape.tasks.env_options import effective_env_kwargs

    path = Path(path)
    what = "a demonstration file written by scape-demos"
    if _size(path) == 0:
        raise InputFileError(f"{path} is empty (expected {what})")
    try:
        meta = read_demo_metadata(path)
    except ValueError as error:
        raise InputFileError(str(error)) from None
    except Exception as error:  # noqa: BLE001 - a truncated .npz is a zipfile.BadZipFile, ...
        raise InputFileError(f"{path} is not {what} (truncated, or another kind of file: "
                             f"{type(error).__name__})") from None
    if not isinstance(meta, dict):
        raise InputFileError(f"{path} is not {what} (its metadata is not a JSON object)")
    check_format(path, meta.get("format_version"), FORMAT_VERSION, what)
    if not _same_env_class(meta.get("env_id", task.gym_id), task.gym_id):
        raise InputFileError(f"{path} holds demonstrations of {meta['env_id']}, not of env "
                             f"'{task.name}' ({task.gym_id})")
    try:
        return load_for_training(
            path, augment=False, required_env_kwargs={**task.demo_env_kwargs, **(env_kwargs or {})},
            env_defaults=effective_env_kwargs(task, {}), held_stiffness=held_stiffness,
            uncertainties=uncertainties, env_version=_env_version(task), episodes=episodes)
    except DemoError as error:
        raise InputFileError(str(error)) from None


def read_motor_map(path: str | os.PathLike | None = None) -> Any:
    """A motor map (``hardware/<robot>/motors*.yaml``; None: the shipped NuFingers one), checked
    field by field (``scape.can.motor_config``)."""
    from scape.can.motor_config import MotorConfigError, load_motor_config

    if path is not None and _size(Path(path)) == 0:
        raise InputFileError(f"{path} is empty (expected a motor map, hardware/nufingers/motors.yaml)")
    try:
        return load_motor_config(path)
    except MotorConfigError as error:
        message = str(error)
        if path is not None and str(path) not in message:
            message = f"{path}: {message.removeprefix(Path(path).name + ':').strip()}"
        raise InputFileError(message) from None


def marker_lines(name: str) -> tuple[str, str]:
    """The lines around a generated table of a page (``scape-report --into``)."""
    return f"<!-- scape-report: {name} -->", f"<!-- /scape-report: {name} -->"


def read_marked_page(path: str | os.PathLike, names: Iterable[str]) -> str:
    """A markdown page holding one pair of ``marker_lines`` for each of ``names``."""
    text = read_text(path, "a markdown page with scape-report markers")
    for name in names:
        begin, end = marker_lines(name)
        if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
            raise InputFileError(f"{path} needs exactly one line '{begin}' and, after it, one "
                                 f"'{end}'")
    return text
