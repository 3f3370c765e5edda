"""Every scape-* command refuses bad values of its options in one line naming the option, exit 2,
no traceback, nothing created (docs/commands.md).

The options come from the commands' own parsers: each option that takes a value either has a
checker from scape.cli.arguments (whose ``bad`` values are fed to it), or choices (a bad choice is
fed), or is listed in FREE_TEXT with the reason it takes any text. An option added without one of
these fails ``test_every_option_with_a_value_is_checked``.
"""
from __future__ import annotations

import argparse
import importlib

import pytest

from scape.cli import arguments

COMMANDS = {  # prog -> module with main(argv)
    "scape-train": "scape.cli.train",
    "scape-eval": "scape.cli.evaluate",
    "scape-plot": "scape.cli.plot",
    "scape-demos": "scape.cli.demos",
    "scape-deploy": "scape.cli.deploy",
    "scape-emulate": "scape.cli.emulate",
    "scape-sweep": "scape.cli.sweep",
    "scape-report": "scape.cli.report",
    "scape-transfer": "scape.cli.transfer",
}

# Options whose value is a name checked against a list when the command runs (one line too).
FREE_TEXT = {
    "scape-train": {"--env": "a task name, checked against the registered tasks",
                    "--method": "a preset name, checked against the presets",
                    "--device": "a torch device; only cpu is accepted, in one line"},
    "scape-eval": {"--env": "a task name, checked against the registered tasks"},
    "scape-deploy": {"--can": "a network interface name, looked up before the bus opens"},
    "scape-emulate": {"--can": "a network interface name, looked up when the bus opens",
                      "--fault": "a fault spec, parsed before the bus opens"},
    "scape-sweep": {"--envs": "task names, checked against the registered tasks",
                    "--methods": "preset names, checked against the presets",
                    "--address": "a Ray address, tried before any trial starts"},
    "scape-report": {"--name": "the name inside the --into page's markers"},
    "scape-transfer": {"--bus": "loopback or a network interface name, looked up first"},
}


class _Captured(Exception):
    """Raised instead of parsing: carries the parser main() built."""


def parser_of(prog: str, monkeypatch) -> argparse.ArgumentParser:
    main = importlib.import_module(COMMANDS[prog]).main
    captured = {}

    def capture(self, args=None, namespace=None):
        captured["parser"] = self
        raise _Captured

    with monkeypatch.context() as patch:
        patch.setattr(arguments.Parser, "parse_args", capture)
        with pytest.raises(_Captured):
            main([])
    return captured["parser"]


def _value_actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if a.nargs != 0 and not isinstance(a, argparse._HelpAction)]


def _name(action: argparse.Action) -> str:
    return action.option_strings[0] if action.option_strings else action.dest


def _cases() -> list[tuple[str, str, str]]:
    """(prog, option, bad value) for every checked option of every command."""
    import pytest as _pytest

    monkeypatch = _pytest.MonkeyPatch()
    try:
        cases = []
        for prog in COMMANDS:
            for action in _value_actions(parser_of(prog, monkeypatch)):
                bad = getattr(action.type, "bad", None)
                if bad is not None:
                    cases += [(prog, _name(action), value) for value in bad]
                elif action.choices is not None:
                    cases.append((prog, _name(action), "no-such-choice"))
        return cases
    finally:
        monkeypatch.undo()


CASES = _cases()


@pytest.mark.parametrize("prog", COMMANDS)
def test_every_option_with_a_value_is_checked(prog, monkeypatch):
    unchecked = [_name(a) for a in _value_actions(parser_of(prog, monkeypatch))
                 if getattr(a.type, "bad", None) is None and a.choices is None
                 and _name(a) not in FREE_TEXT.get(prog, {})]
    assert not unchecked, (f"{prog} {', '.join(unchecked)}: give each a checker from "
                           "scape.cli.arguments (or choices), or list it in FREE_TEXT with why")


@pytest.mark.parametrize("prog", FREE_TEXT)
def test_every_free_text_option_exists(prog, monkeypatch):
    options = {_name(a) for a in _value_actions(parser_of(prog, monkeypatch))}
    assert set(FREE_TEXT[prog]) <= options, set(FREE_TEXT[prog]) - options


def test_the_table_covers_all_nine_commands():
    assert {prog for prog, _, _ in CASES} == set(COMMANDS)
    assert len(CASES) > 150


def _files(root) -> dict:
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*")}


@pytest.mark.parametrize("prog,option,value", CASES)
def test_a_bad_value_is_one_line_naming_the_option(prog, option, value, tmp_path, monkeypatch,
                                                   capsys):
    monkeypatch.chdir(tmp_path)
    before = _files(tmp_path)
    main = importlib.import_module(COMMANDS[prog]).main
    argv = [value] if not option.startswith("-") else [f"{option}={value}"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert lines[0].startswith(f"{prog}: error: argument {option}"), lines[0]
    assert _files(tmp_path) == before
