"""What a free-time half tries again (issue 26), and when: a solved half whose resampling at Ts took the
outline inside the distance is solved again with a larger margin (:func:`retry_margin`), one whose
resampling missed the goal on coarse knots is solved again on finer ones (:func:`finer_knots`), each
from its own solution (:func:`~wl_drake.planning.planner.plan_half` runs the tries)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from wl_drake.errors import PlanningError
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.plan import PlanHalf

RESAMPLE_RETRY_MARGINS = (0.05, 0.1)
"""The program's margins (m) beyond the safety distance of a free-time half solved again, in turn, when
its resampling at Ts took the outline inside the distance (the first solve keeps
:attr:`PlannerOptions.resample_margin`): each from the half before. A retry's margin is at least the
try's margin plus its knots' shortfall and :data:`RESAMPLE_SHORTFALL_EXTRA`, up to the last of these:
a quarry half 6.9 cm short at 0.02 m was short again at 0.05 m and planned at 0.1 m (2026-12-24), so it
goes to 0.1 m at once."""

RESAMPLE_SHORTFALL_EXTRA = 0.01
"""Added to a resampled half's shortfall (m) when it sizes the next try's margin."""


class ResampledShort(PlanningError):
    """A solved free-time half whose resampling at Ts took the outline inside the distance, ``shortfall``
    (m) at its knots at most (0 when only between them)."""

    def __init__(self, message: str, half: PlanHalf, shortfall: float = 0.0):
        super().__init__(message)
        self.half, self.shortfall = half, float(shortfall)


class ResampleFailed(PlanningError):
    """A solved free-time half whose resampling at Ts did not reach the goal within the limits: its
    program's ``knots`` (times, states, inputs) and what its solve cost."""

    def __init__(self, message: str, knots, solve_time_s: float, iterations):
        super().__init__(message)
        self.knots, self.solve_time_s, self.iterations = knots, solve_time_s, iterations


RESAMPLE_KNOT_INTERVAL = 0.25
"""Longest knot interval (s) of the finer program a free-time half is solved again on when its
resampling at Ts failed with knots further apart (:func:`finer_knots`). The Euler rollout at Ts of a
solution at h = 0.35-0.44 s missed the goal by more than the limits leave (the quarry's truck turned by
-0.5 rad, a 25 s half on 60 knots, w_T = 1000, 2026-12-24)."""

FINER_KNOTS_SLACK = 1.1
"""The finer program's knots span this multiple of the failed solution's duration at
:data:`RESAMPLE_KNOT_INTERVAL`, so that its solution is feasible there with room to move."""


def finer_knots(knots, cfg: PlannerOptions) -> PlannerOptions | None:
    """The options of the finer program after a failed resampling of ``knots`` (times, states, inputs):
    ``ceil(FINER_KNOTS_SLACK T / RESAMPLE_KNOT_INTERVAL)`` knots, their interval at most
    :data:`RESAMPLE_KNOT_INTERVAL`; None when the knots were that fine already (once is enough: a finer
    program whose resampling fails again is a failure)."""
    t = np.asarray(knots[0], float)
    if np.diff(t).max() <= RESAMPLE_KNOT_INTERVAL + 1e-9:
        return None
    lo, hi = cfg.knot_interval_bounds
    n = math.ceil(FINER_KNOTS_SLACK * (t[-1] - t[0]) / RESAMPLE_KNOT_INTERVAL)
    return replace(cfg, free_knots=max(n, cfg.free_knots), knot_interval_bounds=(lo, min(hi, RESAMPLE_KNOT_INTERVAL)))


def retry_margin(margin: float, shortfall: float) -> float | None:
    """The margin (m) of the try after one at ``margin`` that its resampling left ``shortfall`` short
    (:data:`RESAMPLE_RETRY_MARGINS`); None when there is no larger one."""
    later = [m for m in RESAMPLE_RETRY_MARGINS if m > margin + 1e-12]
    if not later:
        return None
    return min(max(later[0], margin + shortfall + RESAMPLE_SHORTFALL_EXTRA), later[-1])
