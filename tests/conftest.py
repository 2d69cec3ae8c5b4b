"""Shared pytest configuration for the wl_drake tests.

The tests exercise the checkout they live in, installed or not: CI installs the project
(``pip install -e .``), but ``pytest`` run straight from a clone does not put the
repository root on ``sys.path`` (only ``tests/``). ``pythonpath = ["."]`` under
``[tool.pytest.ini_options]`` in pyproject.toml would do the same and make this unneeded.
"""

import pathlib
import sys

_REPO = str(pathlib.Path(__file__).resolve().parents[1])
if _REPO not in sys.path:
    sys.path.insert(0, _REPO)
