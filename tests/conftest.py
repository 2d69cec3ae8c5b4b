"""Shared pytest fixtures for the wl_drake tests (the package is installed by .ci/run).

The default site's plan is made once per test session (about 3 s of IPOPT/SNOPT on this
machine, which seven modules used to repeat each) and shared read-only: its arrays are made
non-writeable, so that a test that edits the shared plan in place fails at once instead of
changing what the tests after it see. A test that needs an edited plan copies it
(``copy.deepcopy(default_plan)``) or plans a site of its own. Tests of other sites or of
reduced problems plan those themselves.

Tiers (issue 24, docs/testing.md): every test module sets one of the markers ``unit``, ``loop`` or
``system`` in its ``pytestmark``; ``slow`` marks a test whose own run or whose fixture takes more
than ~4 s. A fixture's cost is paid by the first test of its scope that asks for it, whichever
that is, so every test that asks for a fixture of ``SLOW_FIXTURES`` is marked ``slow`` at
collection: the fast tier, ``-m "not slow"``, then never builds it.

``--cpu-durations N`` lists the N tests that used the most CPU time (user + system, of the test
process and of the subprocesses it waited for; setup, call and teardown together) and the CPU time
per module. Unlike ``--durations``' wall times it hardly moves with the machine's load, so it is
the one to read on a shared machine.
"""

import resource
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import pytest

from wl_drake.planning import Plan, PlannerOptions, plan_cycle, plan_half, verify_half
from wl_drake.site import Scenario, load_scenario

SLOW_FIXTURES = {
    "test_shift.py::shifts": "three kinematic shifts, two cycles planned",
    "test_shift.py::multibody_shifts": "three multibody shifts with replanning",
    "test_identification.py::highfidelity": "the identification experiments on the high-fidelity plant",
}
"""``"module file::fixture name"`` (``conftest.py`` for this file's fixtures) -> what it costs: every
test of that module that uses the fixture, directly or through another fixture, is marked ``slow``."""


def pytest_addoption(parser):
    parser.addoption(
        "--cpu-durations",
        type=int,
        default=None,
        metavar="N",
        help="list the N tests that used the most CPU time, and the CPU time per module",
    )


_CPU = defaultdict(lambda: [0.0, 0.0])
"""nodeid -> [CPU seconds, wall seconds] of setup, call and teardown (only with --cpu-durations)."""


def _cpu_s() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if item.config.getoption("cpu_durations") is None:
        yield
        return
    cpu, wall = _cpu_s(), time.perf_counter()
    yield
    _CPU[item.nodeid][0] += _cpu_s() - cpu
    _CPU[item.nodeid][1] += time.perf_counter() - wall


def pytest_terminal_summary(terminalreporter, config):
    n = config.getoption("cpu_durations")
    if n is None or not _CPU:
        return
    write = terminalreporter.write_line
    terminalreporter.section(f"CPU time: the {n} costliest tests (setup + call + teardown)")
    for nodeid, (cpu, wall) in sorted(_CPU.items(), key=lambda kv: -kv[1][0])[:n]:
        write(f"{cpu:8.1f} s cpu {wall:8.1f} s wall  {nodeid}")
    modules = defaultdict(lambda: [0.0, 0.0, 0])
    for nodeid, (cpu, wall) in _CPU.items():
        row = modules[nodeid.split("::")[0]]
        row[0], row[1], row[2] = row[0] + cpu, row[1] + wall, row[2] + 1
    terminalreporter.section("CPU time per module")
    for module, (cpu, wall, count) in sorted(modules.items(), key=lambda kv: -kv[1][0]):
        write(f"{cpu:8.1f} s cpu {wall:8.1f} s wall  {count:4d} tests  {module}")
    total_cpu, total_wall = sum(v[0] for v in _CPU.values()), sum(v[1] for v in _CPU.values())
    write(f"{total_cpu:8.1f} s cpu {total_wall:8.1f} s wall  {len(_CPU):4d} tests  in all")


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
def paper_scenario() -> Scenario:
    """The shipped ``paper`` site: the paper's own, planned by its point model (eq. 4)."""
    return load_scenario("paper")


@pytest.fixture(scope="session")
def paper_plan(paper_scenario) -> Plan:
    """The paper's setting: ``plan_cycle`` of the ``paper`` site with ``collision_model='points'``, once per
    session. For tests whose premise is the point model (the replanner's, the trackers' windows)."""
    plan = plan_cycle(paper_scenario, PlannerOptions(collision_model="points"))
    for half in plan.halves:
        for name in ("t", "x", "u", "direction"):
            getattr(half, name).flags.writeable = False
    return plan


@pytest.fixture(scope="session")
def truck_only_site(default_scenario) -> Scenario:
    """A reduced site for the free-time planner: the default poses with the truck alone (the pile's corner,
    which the outline passes only just, out of the way)."""
    return replace(default_scenario, obstacles=[replace(default_scenario.obstacles[1])])


CHROMIUM_TIMEOUT_S = 300
"""How long a headless Chromium screenshot may take before it counts as hung (s): 10-15 s here, quiet or
loaded; a hang (seen once in a CI run, the process idle for 11 minutes) is killed and run once more."""


def _chromium() -> str:
    """The Chromium on this machine; skipped without one, failed in CI (``.ci/run`` installs it)."""
    import os
    import shutil

    for name in ("chromium", "chromium-browser", "google-chrome"):
        if path := shutil.which(name):
            return path
    if os.environ.get("CI", "").lower() in ("true", "1", "yes"):
        pytest.fail("chromium is not installed; CI needs it for the browser test (.ci/run installs Debian's chromium)")
    pytest.skip("chromium is not installed (apt-get install chromium); in CI this test fails instead")


@pytest.fixture(scope="session")
def chromium_screenshots():
    """``shoot(jobs, window=(1024, 768))``: screenshot each ``(page, png, virtual_time_ms)`` with headless
    Chromium, offline (no host name resolves), in parallel; one that has not finished in
    :data:`CHROMIUM_TIMEOUT_S` is killed and started again once. Asserts each png was written."""
    import subprocess
    import tempfile

    def shoot(jobs, window=(1024, 768)):
        browser = _chromium()
        with tempfile.TemporaryDirectory() as profiles:
            runs = []
            for k, (page, png, budget) in enumerate(jobs):
                argv = [
                    browser,
                    "--headless",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--disable-quic",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no host name resolves
                    f"--user-data-dir={profiles}/{k}",
                    f"--window-size={window[0]},{window[1]}",
                    f"--virtual-time-budget={budget}",
                    f"--screenshot={png}",
                    Path(page).resolve().as_uri(),
                ]
                runs.append((subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT), png, argv))
            for proc, png, argv in runs:
                for attempt in range(2):
                    try:
                        out, _ = proc.communicate(timeout=CHROMIUM_TIMEOUT_S)
                        break
                    except subprocess.TimeoutExpired:
                        proc.kill()
                        proc.communicate()
                        if attempt:
                            raise
                        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
                assert Path(png).exists(), (
                    f"chromium wrote no screenshot (exit {proc.returncode}): {out.decode()[-2000:]}"
                )

    return shoot


@pytest.fixture(scope="session")
def outline_check():
    """``check(site, half)``: :func:`~wl_drake.planning.verify_half` of a pile -> truck half by the outline
    (the site's poses and outline distance), the :class:`~wl_drake.planning.HalfCheck`."""

    def check(site, half):
        return verify_half(
            half,
            site.loading_pose,
            site.unloading_pose,
            site.vehicle,
            site.rectangles(),
            site.safety_distance,
            collision_model="outline",
            outline_safety_distance=site.outline_safety_distance,
        )

    return check


@pytest.fixture(scope="session")
def pile_to_truck():
    """``plan(site, cfg, **kw)``: the site's pile -> truck half by the planner of ``cfg``
    (:func:`~wl_drake.planning.plan_half`, the site's outline distance; ``kw`` passed on)."""

    def plan(site, cfg, **kw):
        return plan_half(
            "pile_to_truck",
            site.loading_pose,
            site.unloading_pose,
            site.planner.N,
            site.planner.Ts,
            site.vehicle,
            site.rectangles(),
            site.safety_distance,
            cfg,
            outline_safety_distance=site.outline_safety_distance,
            **kw,
        )

    return plan


@pytest.fixture(scope="session")
def default_plan_file(default_plan, tmp_path_factory) -> str:
    """``default_plan`` saved as plan.json in a session temporary folder; a ``str``, ready for argv."""
    return str(default_plan.save(tmp_path_factory.mktemp("default_plan") / "plan.json"))
