"""Command line of wl_drake: ``wl-drake <command> [options]`` (or ``python -m wl_drake``).

Commands
--------
validate   load and check a scenario file and print a summary of the site

Adding a command: write ``_add_<command>(subparsers)`` that creates its parser (use
:func:`_add_scenario_arg` for ``--scenario``) and sets ``handler=`` to a function
``(args) -> int``, then call it from :func:`build_parser`. Handlers stay thin: they parse
arguments and call library functions. Bad input raises
:class:`~wl_drake.errors.UserError` (a :class:`~wl_drake.scenario.ScenarioError` is
one); :func:`main` prints it as one line ``wl-drake: error: <message>`` on stderr and
returns the error's exit code (2 for bad input, 3 when planning fails), no traceback.
"""

import argparse
import sys

from wl_drake import __version__
from wl_drake.errors import PlanningError, UserError
from wl_drake.scenario import Scenario, describe_scenario, load_scenario, resolve_scenario, shipped_scenarios

PROG = "wl-drake"


def _add_scenario_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--scenario FILE`` (a path, or the name of a shipped scenario; default: the shipped default)."""
    names = ", ".join(shipped_scenarios())
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        default=None,
        help=f"scenario file (YAML or JSON) or name of a shipped one ({names}); default: default",
    )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load the scenario chosen by ``--scenario`` (see :func:`_add_scenario_arg`)."""
    return load_scenario(resolve_scenario(args.scenario))


def _cmd_validate(args: argparse.Namespace) -> int:
    path = resolve_scenario(args.scenario)
    scenario = load_scenario(path)
    print(f"file:            {path}")
    print(describe_scenario(scenario))
    print("OK: scenario is valid")
    return 0


def _add_validate(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check a scenario file and print a summary of the site",
        description="Load a scenario file, check every field and the poses' clearances, print a summary.",
    )
    _add_scenario_arg(parser)
    parser.set_defaults(handler=_cmd_validate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Plan and track the Y-shaped loading cycle of an articulated wheel loader (wl_drake).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_validate(subparsers)
    return parser


def _error(message: str) -> None:
    # One line whatever the message holds, so scripts can grep it.
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (UserError, PlanningError) as e:
        _error(str(e))
        return int(getattr(e, "exit_code", 2))
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
