"""When a free-time half is solved again (wl_drake.planning.free_retry)."""

import numpy as np
import pytest

from wl_drake.planning import PlannerOptions
from wl_drake.planning.free_retry import FINER_KNOTS_SLACK, RESAMPLE_KNOT_INTERVAL, finer_knots

pytestmark = pytest.mark.unit

CFG = PlannerOptions(timing="free")


def _knots(steps):
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t, np.zeros((len(t), 4)), np.zeros((len(t), 2))


def test_a_failed_resampling_of_coarse_knots_is_solved_again_on_fine_ones():
    steps = [0.45] * 30 + [0.35] * 30  # a 24 s half on 60 knots
    finer = finer_knots(_knots(steps), CFG)
    T = sum(steps)
    assert finer.free_knots == int(np.ceil(FINER_KNOTS_SLACK * T / RESAMPLE_KNOT_INTERVAL))
    assert finer.knot_interval_bounds == (CFG.knot_interval_bounds[0], RESAMPLE_KNOT_INTERVAL)
    assert finer.free_knots * RESAMPLE_KNOT_INTERVAL >= T  # the failed solution fits
    assert (finer.time_weight, finer.resample_margin) == (CFG.time_weight, CFG.resample_margin)


def test_fine_knots_are_not_refined_again():
    assert finer_knots(_knots([RESAMPLE_KNOT_INTERVAL] * 60), CFG) is None
    assert finer_knots(_knots([0.2] * 10 + [0.25] * 50), CFG) is None


def test_the_finer_program_never_has_fewer_knots():
    short = finer_knots(_knots([0.3] * 5), CFG)  # 1.5 s on 5 knots: ceil(1.1 * 1.5 / 0.25) = 7 < 60
    assert short.free_knots == CFG.free_knots
