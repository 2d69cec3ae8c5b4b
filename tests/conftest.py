"""Shared pytest fixtures for the wl_drake tests (the package is installed by .ci/run).

The default site's plan is made once per test session (about 3 s of IPOPT/SNOPT on this
machine, which seven modules used to repeat each) and shared read-only: its arrays are made
non-writeable, so that a test that edits the shared plan in place fails at once instead of
changing what the tests after it see. A test that needs an edited plan copies it
(``copy.deepcopy(default_plan)``) or plans a site of its own. Tests of other sites or of
reduced problems plan those themselves.
"""

import pytest

from wl_drake.planning import Plan, plan_cycle
from wl_drake.site import Scenario, load_scenario

SLOW_FIXTURES = {
    "test_shift.py::shifts": "three kinematic shifts, two cycles planned",
    "test_shift.py::multibody_shifts": "three multibody shifts with replanning",
}
"""``"module file::fixture name"`` (``conftest.py`` for this file's fixtures) -> what it costs: every
test of that module that uses the fixture, directly or through another fixture, is marked ``slow``."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        for key in SLOW_FIXTURES:
            module, name = key.split("::")
            if name in item.fixturenames and module in (item.path.name, "conftest.py"):
                item.add_marker(pytest.mark.slow)
                break


@pytest.fixture(scope="session")
def default_scenario() -> Scenario:
    """The shipped default site (``wl_drake/site/scenarios/default.json``)."""
    return load_scenario()


@pytest.fixture(scope="session")
def default_plan(default_scenario) -> Plan:
    """``plan_cycle(load_scenario())`` with the default planner options, planned once per session."""
    plan = plan_cycle(default_scenario)
    for half in plan.halves:
        for name in ("t", "x", "u", "direction"):
            getattr(half, name).flags.writeable = False
    return plan


@pytest.fixture(scope="session")
def default_plan_file(default_plan, tmp_path_factory) -> str:
    """``default_plan`` saved as plan.json in a session temporary folder; a ``str``, ready for argv."""
    return str(default_plan.save(tmp_path_factory.mktemp("default_plan") / "plan.json"))
