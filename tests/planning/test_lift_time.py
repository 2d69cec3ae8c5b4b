"""The lift-time constraint on a shift's pile -> truck half (issue 29): given a minimum duration, the
shortest half that plans is no shorter, and the machine reaches the unloading pose only at its end,
when the bucket is up. On reduced problems: the search on the default site at Ts = 0.5 s (few knots), the free-time solve
(``sum h >= T_min``) on 30 free knots."""

import dataclasses
import math

import numpy as np
import pytest

from wl_drake.planning import PlannerOptions, ShiftSettings, plan_shift_cycle
from wl_drake.site import load_scenario
from wl_drake.site.scenario import PlannerConfig
from wl_drake.site.truck import TruckPose

pytestmark = [pytest.mark.loop, pytest.mark.slow]

NOMINAL = TruckPose(2.7, 12.2, math.pi)  # the default site's truck
ARRIVED_M = 0.05
"""The rear axle this close to the unloading pose counts as there (m): well above the planner's tolerances."""


@pytest.fixture(scope="module")
def coarse_site():
    return dataclasses.replace(load_scenario("default"), planner=PlannerConfig(N=40, Ts=0.5))


SEARCH = PlannerOptions(collision_model="points")
"""The shortest-half search by the points (the shift's planner before free time; ``--timing fixed``)."""
FREE = PlannerOptions(timing="free", free_knots=30)
"""A shift's default planner (free time, the outline), on 30 knots."""


def _plan(site, lift_s, cfg=SEARCH):
    settings = ShiftSettings(search_iterations=300)
    start = np.asarray(site.loading_pose, float)
    return plan_shift_cycle(site, NOMINAL, start, 0.0, cfg=cfg, settings=settings, min_duration_s=(lift_s, 0.0))


def test_the_pile_to_truck_half_is_no_shorter_than_the_lift_time(coarse_site):
    free = _plan(coarse_site, 0.0)
    assert free.plan is not None, free.reason
    shortest = free.plan.halves[0].N * coarse_site.planner.Ts
    lift = shortest + 5.0  # a boom slower than the shortest half (14 s here): the constraint binds
    bound = _plan(coarse_site, lift)
    assert bound.plan is not None, bound.reason
    half = bound.plan.halves[0]
    assert half.N * coarse_site.planner.Ts >= lift - 1e-9
    assert bound.plan.halves[1].N == free.plan.halves[1].N  # the return half is not constrained
    # The machine is not at the unloading pose before the bucket is up (t >= lift).
    x = np.asarray(half.x)
    gap = np.hypot(*(x[:, :2] - np.asarray(coarse_site.unloading_pose[:2])).T)
    t = np.arange(len(gap)) * coarse_site.planner.Ts
    assert gap[-1] <= ARRIVED_M and t[np.argmax(gap <= ARRIVED_M)] >= lift - 1e-9


def test_a_free_time_half_is_no_shorter_than_the_lift_time():
    site = load_scenario("default")
    Ts = site.planner.Ts
    free = _plan(site, 0.0, FREE)
    assert free.plan is not None, free.reason
    lift = free.plan.halves[0].N * Ts + 2.0  # the boom 2 s slower than the shortest half: it binds
    bound = _plan(site, lift, FREE)
    assert bound.plan is not None, bound.reason
    half = bound.plan.halves[0]
    assert lift - 1e-9 <= half.N * Ts < lift + Ts + 1e-9  # driven slower, not waiting: T = T_min to a knot
    x = np.asarray(half.x)
    gap = np.hypot(*(x[:, :2] - np.asarray(site.unloading_pose[:2])).T)
    assert np.argmax(gap <= ARRIVED_M) * Ts >= lift - Ts - 1e-9  # at the truck only as the bucket comes up
