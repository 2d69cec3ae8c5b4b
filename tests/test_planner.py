"""The NL-MPC planner: constraint satisfaction of real plans, re-verified without the solver."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from wl_drake.errors import PlanningError
from wl_drake.plan import cusp_count, load_plan, point_clearances, verify_half
from wl_drake.planner import PlannerOptions, plan_cycle
from wl_drake.scenario import load_scenario, shipped_scenarios


@pytest.fixture(scope="module", params=sorted(shipped_scenarios()))
def planned(request):
    scenario = load_scenario(shipped_scenarios()[request.param])
    return scenario, plan_cycle(scenario)


def test_every_shipped_site_plans_and_verifies(planned):
    scenario, plan = planned
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    for half, (a, b) in zip(plan.halves, ends):
        assert half.status in ("Success", "Solved To Acceptable Level") or half.status.startswith("Success")
        check = verify_half(half, a, b, scenario.vehicle, scenario.rectangles(), scenario.safety_distance)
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
    assert set(doc["halves"][0]) >= {"name", "t", "x", "u", "direction", "solver", "status", "solve_time_s",
                                     "iterations", "cost", "min_clearance_m", "min_footprint_clearance_m"}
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
    for half, (a, b) in zip(plan.halves, [(small.loading_pose, small.unloading_pose), (small.unloading_pose, small.loading_pose)]):
        assert cusp_count(half.u[:, 0]) == 1
        assert verify_half(half, a, b, small.vehicle, [], small.safety_distance).violations() == []


def test_too_short_a_horizon_fails_with_a_clear_message():
    scenario = load_scenario()
    short = replace(scenario, planner=replace(scenario.planner, N=15))
    with pytest.raises(PlanningError, match="raise planner.N or planner.Ts"):
        plan_cycle(short, PlannerOptions(max_iterations=300))


def test_too_cramped_a_site_fails_naming_the_geometry():
    """The unloading pose 3.5 m beside the loading pose (the truck moved with it): no room for
    the cusp and a turn at the 7.9 m minimum radius. The message points at the geometry too,
    not only at the time, although the initial guess loops wide."""
    scenario = load_scenario()
    truck = scenario.obstacles[1]
    close = replace(scenario, unloading_pose=[3.7, 3.5, scenario.unloading_pose[2], 0.0],
                    obstacles=[scenario.obstacles[0], replace(truck, center=[truck.center[0], 9.2])])
    with pytest.raises(PlanningError, match="no room for a reverse-then-forward path at the minimum turning radius 7.89 m"):
        plan_cycle(close, PlannerOptions(max_iterations=300))


def test_cli_plan_exit_code_3_on_failure(tmp_path):
    doc = json.loads(open(shipped_scenarios()["default"]).read())
    doc["planner"]["N"] = 15
    bad = tmp_path / "short.json"
    bad.write_text(json.dumps(doc))
    r = subprocess.run([sys.executable, "-m", "wl_drake", "plan", "--scenario", str(bad), "--out", str(tmp_path / "o"),
                        "--quiet", "--max-iterations", "300"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 3
    assert "Traceback" not in r.stderr
    assert "planning pile_to_truck failed" in r.stderr
