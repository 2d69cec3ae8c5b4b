"""The suite's tiers (issue 24, docs/testing.md): one tier marker per test module, and the users of an
expensive fixture marked ``slow`` so that the fast tier (``-m "not slow"``) never builds it."""

import ast
from pathlib import Path

import pytest
from conftest import SLOW_FIXTURES

pytestmark = pytest.mark.unit

TESTS = Path(__file__).resolve().parents[1]
TIERS = {"unit", "loop", "system"}


def _module_marks(path: Path) -> list[str]:
    """The marker names of ``pytestmark = pytest.mark.X`` or ``= [pytest.mark.X, ...]`` at module top."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets):
            values = node.value.elts if isinstance(node.value, (ast.List, ast.Tuple)) else [node.value]
            return [ast.unparse(v).removeprefix("pytest.mark.").split("(")[0] for v in values]
    return []


def test_every_test_module_sets_one_tier():
    wrong = []
    for path in sorted(TESTS.rglob("test_*.py")):
        tiers = [m for m in _module_marks(path) if m in TIERS]
        if len(tiers) != 1:
            wrong.append(f"{path.relative_to(TESTS)}: {tiers or 'no tier'}")
    assert not wrong, (
        "each test module needs exactly one tier, e.g. `pytestmark = pytest.mark.unit` below its "
        "imports (unit, loop or system: pyproject.toml and docs/testing.md say which):\n" + "\n".join(wrong)
    )


def test_the_slow_fixtures_exist_and_mark_their_users(request):
    """Each entry of SLOW_FIXTURES names a fixture defined in its module, and every collected test that
    uses it carries ``slow`` (so a renamed fixture cannot leave its users in the fast tier unnoticed)."""
    for key in SLOW_FIXTURES:
        module, name = key.split("::")
        source = next(TESTS.rglob(module)).read_text(encoding="utf-8")
        assert f"def {name}(" in source, f"SLOW_FIXTURES: {key}: no fixture {name} in {module}"
    for item in request.session.items:
        for key in SLOW_FIXTURES:
            module, name = key.split("::")
            if name in item.fixturenames and module in (item.path.name, "conftest.py"):
                assert item.get_closest_marker("slow"), f"{item.nodeid} uses {key} but is not marked slow"
