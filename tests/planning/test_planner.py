"""The NL-MPC planner: constraint satisfaction of real plans, re-verified without the solver."""

import json
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from wl_drake.errors import PlanningError
from wl_drake.planning import PlannerOptions, cusp_count, load_plan, plan_cycle, point_clearances, verify_half
from wl_drake.planning.failure_hint import option_hints
from wl_drake.site import load_scenario, shipped_scenarios

pytestmark = pytest.mark.loop


@pytest.fixture(scope="module", params=sorted(shipped_scenarios()))
def planned(request):
    if request.param == "default":  # planned once per session (tests/conftest.py)
        return request.getfixturevalue("default_scenario"), request.getfixturevalue("default_plan")
    if request.param == "paper":  # the paper's site, by its point model (tests/conftest.py)
        return request.getfixturevalue("paper_scenario"), request.getfixturevalue("paper_plan")
    scenario = load_scenario(shipped_scenarios()[request.param])
    return scenario, plan_cycle(scenario)


def test_every_shipped_site_plans_and_verifies(planned):
    scenario, plan = planned
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    for half, (a, b) in zip(plan.halves, ends):
        assert half.status in ("Success", "Solved To Acceptable Level") or half.status.startswith("Success")
        check = verify_half(
            half,
            a,
            b,
            scenario.vehicle,
            scenario.rectangles(),
            scenario.safety_distance,
            collision_model=plan.collision_model,
            outline_safety_distance=scenario.outline_safety_distance,
        )
        assert plan.collision_model == ("points" if scenario.name == "paper" else "outline")
        assert check.dynamics_residual <= 1e-6
        assert check.endpoint_error == 0.0  # endpoints are fixed by bounds, exactly
        assert check.bound_excess <= 1e-6 and check.rate_excess <= 1e-6
        assert check.min_clearance >= scenario.safety_distance - 1e-3
        assert check.cusps == 1 and check.reverse_first
        assert check.violations() == []
        # The per-point clearance is computed for rear axle, joint and front axle at every knot.
        assert point_clearances(half.x, scenario.vehicle, scenario.rectangles()).shape == (plan.N + 1, 3)
        assert half.iterations is not None and half.iterations > 0
        assert np.all(np.isin(half.direction, [-1, 1]))


def test_plan_file_round_trip_and_scenario_check(planned, tmp_path):
    scenario, plan = planned
    path = plan.save(tmp_path / "plan.json")
    doc = json.loads(path.read_text())
    assert set(doc) >= {"scenario", "scenario_sha256", "Ts", "N", "vehicle", "halves"}
    assert set(doc["halves"][0]) >= {
        "name",
        "t",
        "x",
        "u",
        "direction",
        "solver",
        "status",
        "solve_time_s",
        "iterations",
        "cost",
        "min_clearance_m",
        "min_frame_clearance_m",
    }
    again = load_plan(path, scenario)
    np.testing.assert_array_equal(again.halves[1].x, plan.halves[1].x)
    other = replace(scenario, safety_distance=scenario.safety_distance + 0.1)
    with pytest.raises(Exception, match="plan was made for scenario"):
        load_plan(path, other)


def test_reduced_problem_without_obstacles_is_a_straight_reverse_and_forward():
    """A reduced problem: no obstacles, half the knots (Ts doubled); still one cusp, reverse first."""
    scenario = load_scenario()
    small = replace(scenario, obstacles=[], planner=replace(scenario.planner, N=50, Ts=0.4))
    plan = plan_cycle(small)
    for half, (a, b) in zip(
        plan.halves, [(small.loading_pose, small.unloading_pose), (small.unloading_pose, small.loading_pose)]
    ):
        assert cusp_count(half.u[:, 0]) == 1
        assert verify_half(half, a, b, small.vehicle, [], small.safety_distance).violations() == []


def _short_horizon(scenario):
    """N Ts = 3 s: even the straight line between the poses needs 2.5 m/s."""
    return replace(scenario, planner=replace(scenario.planner, N=15))


def _cramped(scenario):
    """The unloading pose 3.5 m beside the loading pose (the truck moved with it): no room for the
    cusp and a turn at the 7.9 m minimum radius. The message points at the geometry too, not only
    at the time, although the initial guess loops wide."""
    truck = scenario.obstacles[1]
    return replace(
        scenario,
        unloading_pose=[3.7, 3.5, scenario.unloading_pose[2], 0.0],
        obstacles=[scenario.obstacles[0], replace(truck, center=[3.7, 9.2])],
    )


# (case id, site change, planner options, expected message regex): sites that cannot be planned.
# The short horizon runs with the default iteration limit: under a limit of 300 IPOPT stops at the
# limit first and the message (rightly) says to raise --max-iterations instead.
UNPLANNABLE = [
    pytest.param(_short_horizon, PlannerOptions(), "raise planner.N or planner.Ts", id="horizon-too-short"),
    pytest.param(
        _cramped,
        # The point model's failure mode (IPOPT's local infeasibility); the outline's runs to the limit.
        PlannerOptions(max_iterations=300, collision_model="points"),
        "no room for a reverse-then-forward path at the minimum turning radius 7.89 m",
        id="site-too-cramped",
        marks=pytest.mark.slow,
    ),  # 6 s
]


@pytest.mark.parametrize("change, options, message", UNPLANNABLE)
def test_unplannable_site_fails_with_a_clear_message(default_scenario, change, options, message):
    with pytest.raises(PlanningError, match=message):
        plan_cycle(change(default_scenario), options)


def test_a_failed_fixed_half_by_the_outline_names_the_options_that_may_plan_it(default_scenario):
    """The paper's site plans only by its points, and a fixed half starts from a local guess: a failure
    says so (a new user planned the paper's site by the default outline and was told to move the poses)."""
    with pytest.raises(PlanningError) as info:
        plan_cycle(_short_horizon(default_scenario), PlannerOptions())
    text = str(info.value)
    assert "`--timing free`" in text and "`--collision-model points`" in text and "keeps 0.5 m" in text
    assert option_hints(True, False, 0.5) == ""  # free and by the points: nothing more to offer
    assert "--timing" not in option_hints(True, True, 0.4) and "keeps 0.4 m" in option_hints(True, True, 0.4)


@pytest.mark.slow  # 4 s
def test_cli_plan_exit_code_3_on_failure(tmp_path):
    with open(shipped_scenarios()["default"]) as f:
        doc = json.load(f)
    doc["planner"]["N"] = 15
    bad = tmp_path / "short.json"
    bad.write_text(json.dumps(doc))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wl_drake",
            "plan",
            "--scenario",
            str(bad),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
            "--max-iterations",
            "300",
        ],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert r.returncode == 3
    assert "Traceback" not in r.stderr
    assert "planning pile_to_truck failed" in r.stderr


@pytest.mark.slow  # 6 s: a site planned in a subprocess
def test_articulation_margin_plans_inside_the_margin_and_records_it(tmp_path):
    """The plan keeps |gamma| <= gamma_max - margin, still verifies against the machine's
    limits (one cusp, reversing first, clearances), and plan.json carries the margin."""
    small = load_scenario()
    margin = 0.03
    plan = plan_cycle(small, PlannerOptions(articulation_margin=margin))
    ends = [(small.loading_pose, small.unloading_pose), (small.unloading_pose, small.loading_pose)]
    for half, (a, b) in zip(plan.halves, ends):
        assert np.max(np.abs(half.x[:, 3])) <= small.vehicle.gamma_max - margin + 1e-6
        assert verify_half(half, a, b, small.vehicle, small.rectangles(), small.safety_distance).violations() == []
    assert plan.articulation_margin == margin
    plan.save(tmp_path / "plan.json")
    assert load_plan(tmp_path / "plan.json", small).articulation_margin == margin
    # A plan file from before the option reads as margin 0.
    doc = json.loads((tmp_path / "plan.json").read_text())
    del doc["articulation_margin"]
    (tmp_path / "old.json").write_text(json.dumps(doc))
    assert load_plan(tmp_path / "old.json", small).articulation_margin == 0.0


def _bent(scenario):
    return replace(scenario, loading_pose=[0.0, 0.0, 0.0, 0.38])


# (case id, site change, articulation margin (rad), expected message regex): refused before solving.
BAD_MARGINS = [
    pytest.param(None, 0.4, re.escape("must be in [0, gamma_max = 0.4) rad"), id="margin-at-gamma-max"),
    pytest.param(None, -0.01, "must be in", id="margin-negative"),
    pytest.param(None, float("nan"), "must be in", id="margin-nan"),
    pytest.param(
        _bent,
        0.05,
        re.escape("plans |gamma| <= 0.35 rad, but loading_pose has gamma = 0.38"),
        id="margin-leaves-the-loading-pose-infeasible",
    ),
]


@pytest.mark.parametrize("change, margin, message", BAD_MARGINS)
def test_bad_articulation_margin_is_a_clear_error(default_scenario, change, margin, message):
    scenario = change(default_scenario) if change else default_scenario
    with pytest.raises(ValueError, match=message):
        plan_cycle(scenario, PlannerOptions(articulation_margin=margin))


def test_cli_plan_rejects_a_bad_margin_with_exit_2(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "wl_drake", "plan", "--articulation-margin", "0.5", "--out", str(tmp_path), "--quiet"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert r.returncode == 2
    assert r.stderr.strip() == "wl-drake: error: --articulation-margin: must be in [0, gamma_max = 0.4) rad, got 0.5"
