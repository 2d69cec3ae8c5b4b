"""The ``wl-drake`` command line: :func:`main` (the console script) and its parser."""

from wl_drake.cli.messages import PROG
from wl_drake.cli.options import scenario_from_args, settings_from_args
from wl_drake.cli.parser import build_parser, main

__all__ = ["PROG", "build_parser", "main", "scenario_from_args", "settings_from_args"]
