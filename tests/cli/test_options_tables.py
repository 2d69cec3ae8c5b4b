"""Issue 28, item 11: the user guide's options tables are the parser's (docs/user_guide.md between
``<!-- options: COMMAND -->`` markers, written by ``python scripts/options_tables.py``)."""

import re
from pathlib import Path

import pytest

from wl_drake.cli.reference import MARKED, commands, options, render

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[2]
GUIDE = (ROOT / "docs" / "user_guide.md").read_text(encoding="utf-8")
NOT_OURS = {"--durations", "--strict-markers", "--contoller"}
"""Options the guide names that are not wl-drake's: other programs' (pytest), and its example of a misspelt one."""


def test_the_committed_tables_are_the_generated_ones():
    assert render(GUIDE) == GUIDE, "docs/user_guide.md: stale options tables; run python scripts/options_tables.py"


def test_every_command_has_a_table_listing_every_option():
    tables = {m.group("command"): m.group("table") for m in MARKED.finditer(GUIDE)}
    parsers = commands()
    assert set(tables) == set(parsers), set(parsers) ^ set(tables)
    for name, parser in parsers.items():
        for action in options(parser):
            shown = max(action.option_strings, key=len) if action.option_strings else action.metavar
            assert f"`{shown}" in tables[name], f"{name}: {shown} is not in its table"


def test_every_option_the_guide_names_exists():
    known = {o for p in commands().values() for a in p._actions for o in a.option_strings}
    named = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", GUIDE))
    assert not named - known - NOT_OURS, sorted(named - known - NOT_OURS)
