"""How a command's parser names its handler without importing it: :func:`command_handler`.

Each command's parser sets ``handler=command_handler(module, "cmd_<command>")``; the handler's
module (figures, Dask, the simulator) is imported only when the command runs, so building the
parser stays cheap (``validate`` and ``--help`` start at once).
"""

import argparse
from importlib import import_module

COMMANDS = "wl_drake.cli.commands"
"""The module of most handlers (``validate`` and ``operate`` have their own)."""


def command_handler(module: str, name: str):
    """The handler ``module.name``, imported when the command runs: building the parser imports no
    command's modules (figures, Dask, the simulator), so ``validate`` or ``--help`` starts at once."""

    def handler(args: argparse.Namespace) -> int:
        return getattr(import_module(module), name)(args)

    handler.__name__ = handler.__qualname__ = name
    return handler
