"""When a free-time half is solved again (wl_drake.planning.free_retry)."""

import numpy as np
import pytest

from wl_drake.planning import PlannerOptions
from wl_drake.planning.free_retry import (
    FINER_KNOTS_SLACK,
    RESAMPLE_KNOT_INTERVAL,
    SHORT_KNOT_RATIO,
    SHORT_MIN_KNOTS,
    matched_knots,
)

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
