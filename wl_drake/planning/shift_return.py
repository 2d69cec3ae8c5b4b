r"""The move back to the pile after a cycle that ended short of it.

A cycle's plan ends at the pile's loading pose, and the next cycle's plan, made ahead while this one
was driven, starts there. A cycle that ends farther than ``ShiftSettings.return_distance_m`` from
that pose (a safe stop latched on the way back: 4.6 m short on the quarry's high-fidelity shift of
2026-12-24, whose next three cycles then diverged from a plan metres away) is followed by a
*return*: one half (two for a K-turn) from the measured pose at rest (its articulation clipped to the planner's limit,
a start inside the safety distance allowed to regain it) to the loading pose, planned as a cycle's
halves are, one free-time solve (whatever ``cfg.timing``) under the speed margin first, tried in turn:

1. forward, without a cusp: a machine stopped facing the pile drives into it;
2. reversing first with one cusp, as a cycle's halves: what a machine facing away needs (a stop on
   the way to the truck);
3. a K-turn, two halves: forward ``ShiftSettings.return_ahead_m`` (:func:`ahead_pose`: the articulation
   straightened on the way), then reversing first into the pile. A stop on the way back leaves the machine near
   half 1's cusp, its counterweight towards what stopped it and too far across the pile's approach to
   turn into it forward: the quarry's rock, 2026-12-24, where 1 and 2 failed and 3 planned (24 knots
   forward, then 41; driven in 14.0 s with the planning latency).

While a return is planned the machine is held at rest where it was planned from (:func:`hold_plan`, a
plan of its own): a cycle that ended short may still be rolling, or tracking towards its plan's end.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from wl_drake.errors import PlanningError, raise_if_interrupted
from wl_drake.model import f_rear_batch
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.plan import Plan, PlanHalf
from wl_drake.planning.shift_cycle import CyclePlan, free_half, shift_plan, speed_limits, start_pose
from wl_drake.planning.shift_settings import ShiftSettings

RETURN_NAME = "return"
"""The name of a return's half into the pile (the last)."""
AHEAD_NAME = "return_ahead"
"""The name of a K-turn's first half, ahead (:func:`ahead_pose`)."""
HOLD_NAME = "return_wait"
"""The name of the standstill a return's planning holds the machine in (:func:`hold_plan`)."""


def hold_plan(placed, x, duration_s: float, cfg: PlannerOptions, t0: float) -> Plan:
    """A plan at rest at the pose ``x`` (rear-axle state) for ``duration_s`` (s, whole Ts of ``placed``
    at least one), its timeline at ``t0`` (s): what the trackers hold the machine to while a return is
    planned from ``x``."""
    Ts = placed.planner.Ts
    n = max(1, math.ceil(duration_s / Ts - 1e-9))
    states = np.repeat(np.asarray(x, float)[None, :4], n + 1, axis=0)
    half = PlanHalf(HOLD_NAME, Ts * np.arange(n + 1), states, np.zeros((n + 1, 2)), np.ones(n + 1, int))
    return shift_plan(placed, [half], cfg, t0)


def plan_return(placed, start, t0: float, *, cfg: PlannerOptions, settings: ShiftSettings) -> CyclePlan:
    """A plan from the measured pose ``start`` to ``placed``'s loading pose (the site with this cycle's
    truck; one half, two for a K-turn), its timeline at ``t0`` (s), or why there is none (``reason``;
    module docstring)."""
    wall0 = time.perf_counter()
    a, b = start_pose(start, placed, cfg), np.asarray(placed.loading_pose, float)
    limits = speed_limits(placed.vehicle, settings.speed_margin)
    rects, Ts = placed.rectangles(), placed.planner.Ts
    # Where the search finds no path there is no return of its shape to solve for (the local guess is a
    # cycle's, and the quarry's reverse-first return from it failed after 40 s of solves).
    # Free-time whatever the shift's timing: the shortest-half search's Y-shaped guess and one-cusp check
    # cannot drive forward into the pile (from the default plan's cusp it found only cuspless halves,
    # refused up to N = 150, 2026-12-24).
    search = replace(cfg, timing="free", max_iterations=settings.search_iterations, first_guess="search_only")
    tried = []  # the halves tried, planned or not: a return's planning latency is per half
    try:
        halves = _free_return(a, b, Ts, limits, rects, placed, search, settings.return_ahead_m, tried)
    except PlanningError as e:
        raise_if_interrupted()  # an interrupt ends the shift, it is not a return that does not plan
        where = f"({a[0]:.2f}, {a[1]:.2f}, theta {a[2]:.3f}, gamma {a[3]:.3f})"
        return CyclePlan(
            None, placed, f"the return to the pile from {where}: {e}", False, time.perf_counter() - wall0, len(tried)
        )
    plan = shift_plan(placed, [f.half for f in halves], cfg, t0)
    return CyclePlan(plan, placed, "", False, time.perf_counter() - wall0, len(tried), tuple(h.N for h in plan.halves))


def _free_return(a, b, Ts, limits, rects, placed, cfg: PlannerOptions, ahead_m: float, tried: list) -> list:
    """The free-time return's halves (module docstring: forward, reverse first, the K-turn); the last
    one's error. ``tried`` gains the name of each half as it is tried."""
    kw = dict(regain=True)
    for forward in (True, False):
        tried.append(RETURN_NAME)
        try:
            return [free_half(RETURN_NAME, a, b, Ts, limits, rects, placed, cfg, None, forward_only=forward, **kw)]
        except PlanningError:
            raise_if_interrupted()
    mid = ahead_pose(a, placed.vehicle, ahead_m)
    tried.append(AHEAD_NAME)
    first = free_half(AHEAD_NAME, a, mid, Ts, limits, rects, placed, cfg, None, forward_only=True, **kw)
    tried.append(RETURN_NAME)
    return [first, free_half(RETURN_NAME, mid, b, Ts, limits, rects, placed, cfg, None, **kw)]


AHEAD_STEP_M = 0.05
"""Arc-length step (m) of :func:`ahead_pose`'s integration of eq. (1)."""


def ahead_pose(start, p, distance_m: float) -> np.ndarray:
    """Where the machine stands after ``distance_m`` (m) forward from ``start`` with its articulation
    straightened at the articulation rate limit on the way (eq. (1) at 1 m/s, steps of
    :data:`AHEAD_STEP_M`; farther when straightening takes longer), at rest and straight: a pose a forward half reaches as it is, from any
    articulation (a straight line ahead would ask an articulated machine for an S-curve)."""
    x = np.array(start, float)
    v, dt = 1.0, AHEAD_STEP_M
    steps = 0
    # At least distance_m, and on until straight (from gamma_max at gdot_max: 1.6 m on the shipped machine).
    while steps < math.ceil(distance_m / (v * dt) - 1e-9) or abs(x[3]) > p.gdot_max * dt:
        gdot = float(np.clip(-x[3] / dt, -p.gdot_max, p.gdot_max))
        x = x + dt * f_rear_batch(x[None], np.array([[v, gdot]]), p)[0]
        steps += 1
    x[3] = 0.0  # straight within a step's articulation (gdot_max dt)
    return x
