"""The shortest half that plans (issue 14), on a reduced problem: an open site, a short reverse-then-
forward move. Checks what the search promises: the half it returns plans and verifies, the bracket
is within the resolution (a failing N at most ``resolution`` knots below), nothing below the
straight-line bound is tried, and beyond ``n_max`` it fails with the planner's reason."""

import pytest

from wl_drake.errors import PlanningError
from wl_drake.model import VehicleParams
from wl_drake.planning import PlannerOptions, verify_half
from wl_drake.planning.shortest import plan_half_shortest, straight_line_bound

pytestmark = pytest.mark.loop

P = VehicleParams()
START, GOAL = [0.0, 0.0, 0.0, 0.0], [-3.0, 2.5, 0.6, 0.0]
TS = 0.4
CFG = PlannerOptions(max_iterations=300)


@pytest.fixture(scope="module")
def shortest():
    return plan_half_shortest("short", START, GOAL, TS, P, [], 1.0, CFG, n_max=60, n_min=4, resolution=2)


def test_the_half_found_plans_and_the_bracket_is_tight(shortest):
    assert shortest.half.x.shape == (shortest.N + 1, 4)
    assert not verify_half(shortest.half, START, GOAL, P, [], 1.0).violations()
    tried = {a.N: a.success for a in shortest.attempts}
    assert tried[shortest.N] is True
    failed_below = [n for n, ok in tried.items() if not ok and n < shortest.N]
    floor = max(straight_line_bound(START, GOAL, TS, P), 4)
    assert min(tried) >= floor
    # The largest failure (or the floor) lies within the resolution below the answer.
    assert shortest.N - max(failed_below, default=floor - 1) <= 2
    assert all(a.reason for a in shortest.attempts if not a.success)
    assert shortest.wall_time_s > 0.0


def test_the_straight_line_bound():
    assert straight_line_bound(START, GOAL, TS, P) == 4  # 3.9 m at 2.5 m/s in 0.4 s steps


def test_no_plan_up_to_n_max_fails_with_the_reason():
    with pytest.raises(PlanningError, match=r"no plan up to N = 6 \(2.4 s\); last failure: planning far failed"):
        plan_half_shortest("far", START, [-12.0, 8.0, 0.6, 0.0], TS, P, [], 1.0, CFG, n_max=6, n_min=4, n_start=5)


def test_bad_search_settings_are_refused():
    with pytest.raises(ValueError, match="growth > 1"):
        plan_half_shortest("x", START, GOAL, TS, P, [], 1.0, CFG, n_max=60, growth=1.0)
