"""The ``wl-drake`` command line."""

from wl_drake.cli.commands import (
    PROG,
    build_parser,
    main,
    scenario_from_args,
    settings_from_args,
)

__all__ = ["PROG", "build_parser", "main", "scenario_from_args", "settings_from_args"]
