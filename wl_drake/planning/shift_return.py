r"""The move back to the pile after a cycle that ended short of it.

A cycle's plan ends at the pile's loading pose, and the next cycle's plan, made ahead while this one
was driven, starts there. A cycle that ends farther than ``ShiftSettings.return_distance_m`` from
that pose (a safe stop latched on the way back: 4.6 m short on the quarry's high-fidelity shift of
2026-12-24, whose next three cycles then diverged from a plan metres away) is followed by a
*return*: one half from the measured pose at rest (its articulation clipped to the planner's limit,
a start inside the safety distance allowed to regain it) to the loading pose, planned as a cycle's
halves are (``cfg.timing``: the free-time solve or the shortest-half search, under the speed margin
first). A free-time return is tried forward first, without a cusp: a stop on the way back leaves the
machine facing the pile near the cusp, its counterweight towards what stopped it (the quarry's rock,
where the reverse-first return failed: 2026-12-24); then reversing first with one cusp, as a cycle's
halves, which is what a machine facing away needs (a stop on the way to the truck).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from wl_drake.errors import PlanningError, raise_if_interrupted
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.shift_cycle import CyclePlan, free_half, shift_plan, shortest_half, speed_limits, start_pose
from wl_drake.planning.shift_settings import ShiftSettings

RETURN_NAME = "return"
"""The name of a return's one half."""


def plan_return(placed, start, t0: float, *, cfg: PlannerOptions, settings: ShiftSettings) -> CyclePlan:
    """A one-half plan from the measured pose ``start`` to ``placed``'s loading pose (the site with this
    cycle's truck), its timeline at ``t0`` (s), or why there is none (``reason``; module docstring)."""
    wall0 = time.perf_counter()
    a, b = start_pose(start, placed, cfg), np.asarray(placed.loading_pose, float)
    limits = speed_limits(placed.vehicle, settings.speed_margin)
    rects, Ts = placed.rectangles(), placed.planner.Ts
    search = replace(cfg, max_iterations=settings.search_iterations)
    try:
        if cfg.timing == "free":
            found = _free_return(a, b, Ts, limits, rects, placed, search)
        else:
            n_max = int(round(settings.n_max_factor * placed.planner.N))
            D, outline = placed.safety_distance, placed.outline_safety_distance
            found = shortest_half(
                RETURN_NAME, a, b, Ts, limits, rects, D, search, n_max, None, regain=True, outline=outline
            )
    except PlanningError as e:
        raise_if_interrupted()  # an interrupt ends the shift, it is not a return that does not plan
        where = f"({a[0]:.2f}, {a[1]:.2f}, theta {a[2]:.3f})"
        return CyclePlan(
            None, placed, f"the return to the pile from {where}: {e}", False, time.perf_counter() - wall0, 1
        )
    plan = shift_plan(placed, [found.half], cfg, t0)
    return CyclePlan(plan, placed, "", False, time.perf_counter() - wall0, len(found.attempts), (found.half.N,))


def _free_return(a, b, Ts, limits, rects, placed, cfg: PlannerOptions):
    """The free-time return: forward only, else reverse first (module docstring); the last one's error."""
    try:
        return free_half(RETURN_NAME, a, b, Ts, limits, rects, placed, cfg, None, regain=True, forward_only=True)
    except PlanningError:
        raise_if_interrupted()
    return free_half(RETURN_NAME, a, b, Ts, limits, rects, placed, cfg, None, regain=True)
