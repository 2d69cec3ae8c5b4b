"""When a free-time half is solved again (wl_drake.planning.free_retry)."""

import numpy as np
import pytest

from wl_drake.planning import PlannerOptions
from wl_drake.planning.free_retry import (
    FINER_KNOTS_SLACK,
    RESAMPLE_KNOT_INTERVAL,
    SHORT_KNOT_RATIO,
    SHORT_MIN_KNOTS,
    clearance_shortfall,
    matched_knots,
)
from wl_drake.planning.outline_check import OutlineCheck
from wl_drake.planning.plan import HalfCheck

pytestmark = pytest.mark.unit

CFG = PlannerOptions(timing="free")
TS = 0.2


def _knots(steps):
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t, np.zeros((len(t), 4)), np.zeros((len(t), 2))


def test_a_failed_resampling_of_coarse_knots_is_solved_again_on_fine_ones():
    steps = [0.45] * 30 + [0.35] * 30  # a 24 s half on 60 knots
    finer = matched_knots(_knots(steps), CFG, TS)
    T = sum(steps)
    assert finer.free_knots == int(np.ceil(FINER_KNOTS_SLACK * T / RESAMPLE_KNOT_INTERVAL))
    assert finer.knot_interval_bounds == (CFG.knot_interval_bounds[0], RESAMPLE_KNOT_INTERVAL)
    assert finer.free_knots * RESAMPLE_KNOT_INTERVAL >= T  # the failed solution fits
    assert (finer.time_weight, finer.resample_margin) == (CFG.time_weight, CFG.resample_margin)


def test_fine_knots_are_not_refined_again():
    assert matched_knots(_knots([RESAMPLE_KNOT_INTERVAL] * 60), CFG, TS) is None
    assert matched_knots(_knots([0.2] * 10 + [0.25] * 50), CFG, TS) is None


def test_the_finer_program_never_has_fewer_knots():
    short = matched_knots(_knots([0.3] * 5), CFG, TS)  # 1.5 s on 5 knots: ceil(1.1 * 1.5 / 0.25) = 7 < 60
    assert short.free_knots == CFG.free_knots


def test_a_failed_resampling_of_a_short_half_on_fine_knots_is_solved_again_on_knots_of_ts():
    steps = [0.0759] * 60  # a return to the pile from 4 m: 4.55 s on 60 knots
    again = matched_knots(_knots(steps), CFG, TS)
    assert again.free_knots == int(np.ceil(sum(steps) / TS)) == 23
    assert again.knot_interval_bounds == (TS, CFG.knot_interval_bounds[1])
    # Tiny halves keep a program of some knots; knots near Ts are not solved again.
    assert matched_knots(_knots([0.05] * 12), CFG, TS).free_knots == SHORT_MIN_KNOTS
    assert matched_knots(_knots([SHORT_KNOT_RATIO * TS + 1e-3] * 60), CFG, TS) is None
    # Once on knots of Ts, a second failure is a failure.
    assert matched_knots(_knots([TS] * 23), again, TS) is None


def _check(min_clearance=1.2, rate_excess=-1.0, outline=None):
    """A verified half's check: one cusp, reverse first, on eq. (3) at its ends; the points kept 1 m."""
    model = "points" if outline is None else "outline"
    return HalfCheck(0.0, 0.0, -1.0, rate_excess, min_clearance, 1.0, 1, True, collision_model=model, outline=outline)


def test_a_half_short_only_of_its_clearance_is_retried_by_either_model():
    """The points' clearance alone (a free-time half resampled 3.9 cm inside the points' 1 m: the quarry's
    first shift cycle by the points, 2026-12-24, which fell back to 30 s halves before) gives its
    shortfall, as the outline's problems alone do; another problem beside it, or none, gives None."""
    short = _check(min_clearance=0.961)
    assert clearance_shortfall(short, short.violations(), 0.5) == pytest.approx(0.039)
    also = _check(min_clearance=0.961, rate_excess=1e-3)
    assert len(also.violations()) == 2 and clearance_shortfall(also, also.violations(), 0.5) is None
    assert clearance_shortfall(_check(), _check().violations(), 0.5) is None
    inside = OutlineCheck(0.47, 0.45, ["t = 3.2 s: front frame 0.47 m from pile"])
    out = _check(outline=inside)
    assert clearance_shortfall(out, out.violations(), 0.5) == pytest.approx(0.03)
    between = OutlineCheck(0.52, 0.45, ["between knots: front frame 0.45 m from pile"])
    assert clearance_shortfall(_check(outline=between), between.problems, 0.5) == 0.0
    assert clearance_shortfall(_check(outline=between), [*between.problems, "cusps 2"], 0.5) is None
