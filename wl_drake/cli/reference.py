"""The options tables of docs/user_guide.md, written from the parser (issue 28, item 11).

The guide's table of a command's options sits between ``<!-- options: COMMAND -->`` and
``<!-- /options -->``; :func:`render` replaces what is between each pair by :func:`options_table`
of that command, so that the guide lists every option the command takes, and only those, with its
``--help`` text (which states the default). ``python scripts/options_tables.py`` rewrites the guide;
``tests/cli/test_options_tables.py`` checks that the committed tables are the generated ones.
"""

from __future__ import annotations

import argparse
import re

from wl_drake.cli.parser import build_parser

BEGIN = "<!-- options: {command} -->"
END = "<!-- /options -->"
MARKED = re.compile(r"<!-- options: (?P<command>[\w-]+) -->\n(?P<table>.*?)<!-- /options -->", re.S)


def commands(parser: argparse.ArgumentParser | None = None) -> dict[str, argparse.ArgumentParser]:
    """Each command's parser, by name, in the order of ``wl-drake --help``."""
    parser = parser or build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _synopsis(action: argparse.Action) -> str:
    """How the option is written: ``--plant kinematic|highfidelity``, ``--horizon N``, ``--quiet``."""
    if not action.option_strings:
        return action.metavar or action.dest.upper()
    flag = max(action.option_strings, key=len)
    if action.nargs == 0:
        return flag
    if action.choices is not None and action.metavar is None:
        value = "|".join(str(c) for c in action.choices)
    elif isinstance(action.metavar, tuple):
        value = " ".join(action.metavar)
    else:
        value = action.metavar or action.dest.upper()
    if action.nargs in ("+", "*"):
        value = f"{value} [{value} ...]" if action.choices is None else f"{value} ..."
    elif isinstance(action.nargs, int) and not isinstance(action.metavar, tuple):
        value = " ".join([value] * action.nargs)
    return f"{flag} {value}"


def options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The options and arguments of a command as its ``--help`` lists them, without ``--help``."""
    return [a for a in parser._actions if a.help != argparse.SUPPRESS and not isinstance(a, argparse._HelpAction)]


def options_table(parser: argparse.ArgumentParser) -> str:
    """A markdown table of the command's options: how each is written, and its ``--help`` text."""
    rows = ["| option | what (default) |", "|---|---|"]
    for action in options(parser):
        required = " (required)" if action.required and action.option_strings else ""
        rows.append(f"| `{_cell(_synopsis(action))}`{required} | {_cell(action.help or '')} |")
    return "\n".join(rows) + "\n"


def render(text: str, parser: argparse.ArgumentParser | None = None) -> str:
    """``text`` with every marked table replaced by the generated one (an unknown command is a ValueError)."""
    parsers = commands(parser)

    def table(match: re.Match) -> str:
        name = match.group("command")
        if name not in parsers:
            raise ValueError(f"{BEGIN.format(command=name)}: no such command (commands: {', '.join(parsers)})")
        return f"{BEGIN.format(command=name)}\n{options_table(parsers[name])}{END}"

    return MARKED.sub(table, text)


__all__ = ["BEGIN", "END", "MARKED", "commands", "options", "options_table", "render"]
