"""The ``wl-drake`` command line: :func:`main` (the console script) and its parser."""

from wl_drake.cli.commands import PROG, build_parser, main
from wl_drake.cli.options import scenario_from_args, settings_from_args

__all__ = ["PROG", "build_parser", "main", "scenario_from_args", "settings_from_args"]
