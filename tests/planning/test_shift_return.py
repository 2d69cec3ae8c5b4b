"""The return to the pile after a cycle that ended short of it (wl_drake/planning/shift_return.py)."""

from dataclasses import replace

import numpy as np
import pytest

from wl_drake.model import f_rear_batch
from wl_drake.planning import (
    AHEAD_NAME,
    RETURN_NAME,
    PlannerOptions,
    ShiftSettings,
    cusp_count,
    cusp_indices,
    plan_return,
    verify_half,
)
from wl_drake.planning.outline_check import kept_clearance
from wl_drake.planning.plan import driving_direction, min_frame_clearance
from wl_drake.planning.shift_return import ahead_pose
from wl_drake.site import load_scenario, resolve_scenario
from wl_drake.site.truck import TruckPose, place_truck

pytestmark = pytest.mark.unit

FREE = PlannerOptions(collision_model="outline", timing="free")


def _mid_return(plan) -> np.ndarray:
    """Where a stop on the way back leaves the machine: half 1's cusp, a few metres short of the pile."""
    h = plan.halves[1]
    return np.array(h.x[int(cusp_indices(h.u[:, 0])[0])], float)


def test_a_return_from_the_cusp_of_the_way_back_plans_one_verified_half_to_the_loading_pose(
    default_scenario, default_plan
):
    start = _mid_return(default_plan)
    assert np.hypot(*(start[:2] - default_scenario.loading_pose[:2])) > 2.0  # metres short, not a nudge
    cp = plan_return(default_scenario, start, 7.0, cfg=FREE, settings=ShiftSettings())
    assert cp.reason == "" and cp.plan is not None
    (half,) = cp.plan.halves
    assert half.name == RETURN_NAME and cp.plan.t0 == 7.0 and cp.knots == (half.N,)
    np.testing.assert_allclose(half.x[0], start, atol=1e-6)
    np.testing.assert_allclose(half.x[-1], default_scenario.loading_pose, atol=1e-6)
    # Forward into the pile from where it stands (tried first), or reversing first with one cusp.
    forward = cusp_count(half.u[:, 0]) == 0
    assert forward or (cusp_count(half.u[:, 0]) == 1 and driving_direction(half.u[:, 0])[0] < 0)
    assert not forward or np.all(half.u[:, 0] >= -1e-9)
    # Re-verified here, not only by the planner: the machine's limits, eq. (3) at Ts, the outline.
    check = verify_half(
        half,
        start,
        default_scenario.loading_pose,
        default_scenario.vehicle,
        default_scenario.rectangles(),
        default_scenario.safety_distance,
        collision_model="outline",
        outline_safety_distance=default_scenario.outline_safety_distance,
        forward_only=forward,
    )
    assert check.violations() == []
    # The shape is checked: the same half against the other shape fails on it alone.
    other = replace(check, forward_only=not forward).violations()
    assert len(other) >= 1 and all("cusp" in v or "reverse" in v for v in other)
    frames = min_frame_clearance(half.x, default_scenario.vehicle, default_scenario.rectangles())
    assert frames >= default_scenario.outline_safety_distance - 1e-3
    # Under the speed margin: the trackers keep the machine's full speed to catch up.
    v_plan = (1.0 - ShiftSettings().speed_margin) * default_scenario.vehicle.v_max
    assert np.max(np.abs(half.u[:, 0])) <= v_plan + 1e-6


def test_a_return_is_one_free_time_solve_in_a_shift_of_the_shortest_half_search_too(default_scenario, default_plan):
    """The search's halves reverse first with one cusp: from half 1's cusp it found only cuspless ones."""
    start = _mid_return(default_plan)
    fixed = PlannerOptions(collision_model="outline", timing="fixed")
    cp = plan_return(default_scenario, start, 0.0, cfg=fixed, settings=ShiftSettings())
    free = plan_return(default_scenario, start, 0.0, cfg=FREE, settings=ShiftSettings())
    assert cp.reason == "" and [h.N for h in cp.plan.halves] == [h.N for h in free.plan.halves]
    np.testing.assert_allclose(cp.plan.halves[-1].x, free.plan.halves[-1].x)


def test_a_return_that_cannot_plan_says_why_and_raises_nothing(default_scenario):
    pile = next(o for o in default_scenario.obstacles if o.name == "pile")
    inside = np.array([pile.center[0], pile.center[1], 0.0, 0.0])
    cp = plan_return(default_scenario, inside, 0.0, cfg=FREE, settings=ShiftSettings())
    assert cp.plan is None and cp.reason.startswith("the return to the pile from (")
    assert "inside an obstacle" in cp.reason


@pytest.mark.parametrize(
    "field, value, message",
    [("return_distance_m", 0.0, "return_distance_m: must be > 0"), ("return_latency_s", -1.0, "return_latency_s")],
)
def test_the_return_settings_are_validated_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        ShiftSettings(**{field: value}).validate()


@pytest.mark.slow  # a forward and a reverse-first return fail before the K-turn plans: 7-17 s here
def test_a_machine_stopped_with_its_counterweight_at_the_quarrys_rock_returns_by_a_k_turn():
    """Where the quarry's high-fidelity shift stopped (2026-12-24): 4.6 m short of the loading pose near
    half 1's cusp, the rock behind; forward it cannot turn into the pile, reversing it would hit the rock."""
    site = load_scenario(resolve_scenario("quarry"))
    placed = place_truck(site, TruckPose(16.0108, -13.7735, 0.1067))
    start = np.array([5.4195, 5.4977, -0.1030, -0.1970])  # the logged stop
    cp = plan_return(placed, start, 0.0, cfg=FREE, settings=ShiftSettings())
    assert cp.reason == "" and [h.name for h in cp.plan.halves] == [AHEAD_NAME, RETURN_NAME]
    ahead, back = cp.plan.halves
    mid = ahead_pose(start, placed.vehicle, ShiftSettings().return_ahead_m)
    c0 = float(kept_clearance(start[None], placed.vehicle, placed.rectangles())[0])
    assert c0 < placed.outline_safety_distance  # it stopped inside the distance, and regains it
    common = dict(collision_model="outline", outline_safety_distance=placed.outline_safety_distance)
    args = (placed.vehicle, placed.rectangles(), placed.safety_distance)
    first = verify_half(ahead, start, mid, *args, start_clearance=c0, forward_only=True, **common)
    assert first.violations() == [] and np.all(ahead.u[:, 0] >= -1e-9)
    second = verify_half(back, mid, placed.loading_pose, *args, **common)
    assert second.violations() == [] and cusp_count(back.u[:, 0]) == 1


@pytest.mark.parametrize("gamma", [-0.3, 0.0, 0.25])
def test_the_k_turns_first_goal_is_ahead_straightened_and_reached_by_eq_1(default_scenario, gamma):
    p = default_scenario.vehicle
    start = np.array([1.0, 2.0, 0.4, gamma])
    mid = ahead_pose(start, p, 3.0)
    assert mid[3] == 0.0
    travelled = np.hypot(*(mid[:2] - start[:2]))
    assert 3.0 - 0.2 <= travelled <= 3.0 + 1e-9  # an arc of 3 m, nearly straight
    ahead = np.array([np.cos(start[2]), np.sin(start[2])]) @ (mid[:2] - start[:2])
    assert ahead > 2.5  # forward, not back
    if gamma == 0.0:
        np.testing.assert_allclose(mid, start + [3.0 * np.cos(0.4), 3.0 * np.sin(0.4), 0.0, 0.0], atol=1e-9)
    else:  # eq. (1): straightening the articulation while driving turns the rear body
        assert mid[2] != pytest.approx(start[2], abs=1e-3)


def test_a_short_k_turn_drives_on_until_its_articulation_is_straight(default_scenario):
    """From the articulation limit, 0.3 m is too short to straighten it at the rate limit: the goal is
    as far ahead as that takes, and eq. (1) from the start reaches it (its articulation within a step)."""
    p = default_scenario.vehicle
    start = np.array([0.0, 0.0, 0.0, p.gamma_max])
    mid = ahead_pose(start, p, 0.3)
    needed = p.gamma_max / p.gdot_max  # s at 1 m/s: m
    travelled = np.hypot(*mid[:2])
    assert needed - 0.1 <= travelled <= needed + 0.1
    # The same drive, integrated here at a tenth of the step, ends where ahead_pose says.
    x, dt = start.copy(), 0.005
    for _ in range(int(round(travelled / dt))):
        x = x + dt * f_rear_batch(x[None], np.array([[1.0, np.clip(-x[3] / dt, -p.gdot_max, p.gdot_max)]]), p)[0]
    np.testing.assert_allclose(x[:3], mid[:3], atol=0.06)
    assert abs(x[3]) < 0.02
