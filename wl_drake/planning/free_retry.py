"""What a free-time half tries again (issue 26), and when: a solved half whose resampling at Ts took the
outline (or the axle points) inside the distance is solved again with a larger margin (:func:`retry_margin`,
:func:`clearance_shortfall`), one whose
resampling missed the goal on knots far from Ts is solved again on knots nearer it (:func:`matched_knots`), each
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
its resampling at Ts took the outline (or the axle points) inside the distance (the first solve keeps
:attr:`PlannerOptions.resample_margin`): each from the half before. A retry's margin is at least the
try's margin plus its knots' shortfall and :data:`RESAMPLE_SHORTFALL_EXTRA`, up to the last of these:
a quarry half 6.9 cm short at 0.02 m was short again at 0.05 m and planned at 0.1 m (2026-12-24), so it
goes to 0.1 m at once."""

RESAMPLE_SHORTFALL_EXTRA = 0.01
"""Added to a resampled half's shortfall (m) when it sizes the next try's margin."""


class ResampledShort(PlanningError):
    """A solved free-time half whose resampling at Ts took the outline (or the axle points) inside the
    distance, ``shortfall`` (m) at its knots at most (0 when only between them)."""

    def __init__(self, message: str, half: PlanHalf, shortfall: float = 0.0):
        super().__init__(message)
        self.half, self.shortfall = half, float(shortfall)


def clearance_shortfall(check, problems: list[str], outline_distance: float) -> float | None:
    """How far (m, >= 0) a verified half's knots come inside the distance when every one of its
    ``problems`` is its collision model's clearance (the outline's, kept ``outline_distance``, or the axle
    points', kept the site's ``safety_distance``), else None: what a retry at a larger margin can mend.
    From a start inside the distance the knots' least value is the start's: the retry then goes to the
    last margin."""
    if check.outline is not None:
        if not problems or not set(problems) <= set(check.outline.problems):
            return None
        return max(0.0, float(outline_distance) - check.outline.min_knot_clearance)
    if len(problems) != 1 or not problems[0].startswith("clearance "):
        return None  # the points' clearance is one problem (HalfCheck.violations)
    return max(0.0, check.safety_distance - check.min_clearance)


class ResampleFailed(PlanningError):
    """A solved free-time half whose resampling at Ts did not reach the goal within the limits: its
    program's ``knots`` (times, states, inputs) and what its solve cost."""

    def __init__(self, message: str, knots, solve_time_s: float, iterations):
        super().__init__(message)
        self.knots, self.solve_time_s, self.iterations = knots, solve_time_s, iterations


RESAMPLE_KNOT_INTERVAL = 0.25
"""Longest knot interval (s) of the finer program a free-time half is solved again on when its
resampling at Ts failed with knots further apart (:func:`matched_knots`). The Euler rollout at Ts of a
solution at h = 0.35-0.44 s missed the goal by more than the limits leave (the quarry's truck turned by
-0.5 rad, a 25 s half on 60 knots, w_T = 1000, 2026-12-24)."""

FINER_KNOTS_SLACK = 1.1
"""The finer program's knots span this multiple of the failed solution's duration at
:data:`RESAMPLE_KNOT_INTERVAL`, so that its solution is feasible there with room to move."""


SHORT_KNOT_RATIO = 0.75
"""A solution whose knots are all closer than this fraction of Ts and whose resampling at Ts failed is
solved again on knots of Ts at least (:func:`matched_knots`): a short half (a return to the pile from
4 m, 4.6 s on 60 knots of 0.076 s, 2026-12-24) uses its limits at a resolution that knots of Ts cannot
follow."""

SHORT_MIN_KNOTS = 10
"""The fewest knots of that program (-)."""


def matched_knots(knots, cfg: PlannerOptions, Ts: float) -> PlannerOptions | None:
    """The options of the program after a failed resampling of ``knots`` (times, states, inputs) at
    ``Ts`` (s), solved from its solution: on knots further apart than :data:`RESAMPLE_KNOT_INTERVAL`,
    ``ceil(FINER_KNOTS_SLACK T / RESAMPLE_KNOT_INTERVAL)`` knots (no fewer than ``cfg``'s) of at most
    that interval; on knots all closer than :data:`SHORT_KNOT_RATIO` Ts, ``ceil(T / Ts)`` knots (no
    fewer than :data:`SHORT_MIN_KNOTS`) of Ts at least; None otherwise (the knots matched Ts already:
    a program whose resampling fails again is a failure)."""
    t = np.asarray(knots[0], float)
    steps, T = np.diff(t), float(t[-1] - t[0])
    lo, hi = cfg.knot_interval_bounds
    if steps.max() > RESAMPLE_KNOT_INTERVAL + 1e-9:
        n = math.ceil(FINER_KNOTS_SLACK * T / RESAMPLE_KNOT_INTERVAL)
        return replace(
            cfg, free_knots=max(n, cfg.free_knots), knot_interval_bounds=(lo, min(hi, RESAMPLE_KNOT_INTERVAL))
        )
    if steps.max() < SHORT_KNOT_RATIO * Ts and lo < Ts < hi:
        n = max(SHORT_MIN_KNOTS, math.ceil(T / Ts - 1e-9))
        return replace(cfg, free_knots=n, knot_interval_bounds=(Ts, hi))
    return None


def retry_margin(margin: float, shortfall: float) -> float | None:
    """The margin (m) of the try after one at ``margin`` that its resampling left ``shortfall`` short
    (:data:`RESAMPLE_RETRY_MARGINS`); None when there is no larger one."""
    later = [m for m in RESAMPLE_RETRY_MARGINS if m > margin + 1e-12]
    if not later:
        return None
    return min(max(later[0], margin + shortfall + RESAMPLE_SHORTFALL_EXTRA), later[-1])
