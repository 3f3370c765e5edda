"""Env options from the command line: ``--env-kwargs KEY=VALUE ...`` (the convention of
rl-baselines3-zoo), checked against the task env's constructor.

The options of a task are the keyword parameters of its env class with a scalar default (bool,
int, float, str), except those the toolkit sets itself (``control``, ``uncertainties``, the
rendering ones). A value is read as the type of its default (``true``/``false`` for a bool). The
parsed options are then tried on the env once, so a value out of range is refused with the env's
own one-line message before anything is written.
"""
from __future__ import annotations

import inspect
import math
from collections.abc import Iterable, Mapping
from typing import Any

from scape.tasks import Task

# Parameters the toolkit sets itself; not env options.
RESERVED = ("control", "uncertainties", "render_mode", "render_size")
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


class EnvOptionError(ValueError):
    """A bad ``--env-kwargs`` item: one-line message naming the key."""


def env_class(task: Task) -> type | None:
    """The env class behind ``task``'s Gymnasium id; None for a task that builds its env itself
    (no Gymnasium registration)."""
    import gymnasium

    if task.gym_id not in gymnasium.registry:
        return None
    entry_point = gymnasium.spec(task.gym_id).entry_point
    if callable(entry_point):
        return entry_point
    module, _, name = str(entry_point).partition(":")
    import importlib

    return getattr(importlib.import_module(module), name)


def env_option_defaults(task: Task) -> dict[str, Any]:
    """Every env option of ``task`` with its default: the env constructor's, or the task's
    Gymnasium registration's. The kwargs that make the task what it is (``Task.demo_env_kwargs``,
    e.g. NuFingers' transmission) are not options."""
    import gymnasium

    cls = env_class(task)
    if cls is None:
        return {}
    registered = gymnasium.spec(task.gym_id).kwargs or {}
    defaults = {}
    for name, parameter in inspect.signature(cls.__init__).parameters.items():
        value = registered.get(name, parameter.default)
        if name in RESERVED or name in task.demo_env_kwargs or value is inspect.Parameter.empty:
            continue
        if isinstance(value, (bool, int, float, str)):
            defaults[name] = value
    return defaults


def _parse_value(key: str, text: str, default: Any) -> Any:
    kind = type(default)
    if kind is bool:
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise EnvOptionError(f"--env-kwargs {key}: expected true or false, got '{text}'")
    if kind in (int, float):
        try:
            value = kind(text)
        except ValueError:
            raise EnvOptionError(f"--env-kwargs {key}: expected {'an integer' if kind is int else 'a number'}"
                                 f", got '{text}'") from None
        if not math.isfinite(value):
            raise EnvOptionError(f"--env-kwargs {key}: expected a finite number, got '{text}'")
        return value
    return text


def parse_env_kwargs(task: Task, items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` items as env kwargs of ``task``; :class:`EnvOptionError` for an unknown key,
    a repeated one, or a value of the wrong type."""
    defaults = env_option_defaults(task)
    parsed: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise EnvOptionError(f"--env-kwargs takes KEY=VALUE items, got '{item}'")
        if key not in defaults:
            raise EnvOptionError(f"--env-kwargs {key}: not an option of env '{task.name}'; its "
                                 f"options: {', '.join(sorted(defaults)) or 'none'}")
        if key in parsed:
            raise EnvOptionError(f"--env-kwargs {key}: given twice")
        parsed[key] = _parse_value(key, text.strip(), defaults[key])
    return parsed


def check_env_kwargs(task: Task, env_kwargs: Mapping[str, Any], control: str = "stiffness") -> None:
    """Build the env once with ``env_kwargs``: :class:`EnvOptionError` with the env's message for
    a value it refuses (out of range, unknown choice)."""
    unknown = sorted(set(env_kwargs) - set(env_option_defaults(task)))
    if unknown:
        raise EnvOptionError(f"--env-kwargs {unknown[0]}: not an option of env '{task.name}'")
    try:
        env = task.make(control, True, **dict(env_kwargs))
    except (ValueError, TypeError) as error:
        raise EnvOptionError(f"--env-kwargs: {error}") from None
    env.close()


def effective_env_kwargs(task: Task, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """All env options of ``task``: its defaults updated with ``env_kwargs``."""
    return {**env_option_defaults(task), **dict(env_kwargs)}


def describe_env_kwargs(env_kwargs: Mapping[str, Any]) -> str:
    """``key=value`` items, sorted (report columns and method labels); '' for none."""
    def text(value: Any) -> str:
        return str(value).lower() if isinstance(value, bool) else str(value)

    return " ".join(f"{k}={text(v)}" for k, v in sorted(env_kwargs.items()))
