r"""Replanning the rest of a half from the measured state (issue 13), warm-started from the plan in force.

The rest of half ``h`` from its knot ``k`` is the half's NLP (4) on ``n`` knots of the same Ts, from the
state at the swap to the half's goal pose at rest, with a slack on the clearance while the plan regains
the safety distance: one attempt is :mod:`wl_drake.planning.rest_program`. Here: the arguments' checks,
the screens that no attempt could pass, the knot counts tried and each attempt's warm start.

``u_start``: the command in force at the swap (reference and rate limit continuous across it).
``n = N_h - k`` first (``N_h``: the half's knots), longer when that does not plan.

Warm start: the plan's tail shifted to x_start; by Bellman's principle a replan from the planned state
reproduces it (tests/planning/test_replan.py). A lengthened rest starts from a re-approach (brake, then reverse-
then-forward): the time-stretched tail, no room for the manoeuvre a late deviation needs, took 150-300
IPOPT iterations or failed where this took 17-46.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from wl_drake.model import Rectangle, VehicleParams, f_rear_batch
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.initial_guess import GuessConfig, initial_guess
from wl_drake.planning.plan import Plan, PlanHalf
from wl_drake.planning.plan_splice import _check_knot
from wl_drake.planning.rest_program import _TOL, _TOL_CLEAR, ReplanResult, _solve, knot_clearances

DEFAULT_EXTRA_KNOTS = (25, 50)
"""Knots added, in turn, when the rest does not plan in its own knots (5 s, 10 s at Ts = 0.2)."""

BLEND_KNOTS = 10
"""Knots over which the warm start's offset from the old tail fades to zero (2 s at Ts = 0.2)."""

REAPPROACH_GUESS = GuessConfig(
    back_distances=(3.0, 5.0, 7.0, 9.0, 12.0),
    back_angles_deg=tuple(range(-60, 61, 30)),
    turn_headings_deg=tuple(range(-90, 91, 30)),
)
"""The re-approach's grid: 175 candidates, the planner's 1309 (its search counts: 0.13 s, not 1 s)."""

REPLAN_TOL = 1e-2
"""IPOPT's tol without ``cfg`` (the planner's: 1e-4): 7 % fewer iterations, within 0.6 mm of the plan's tail."""

REPLAN_MAX_ITERATIONS = 80
"""IPOPT's limit per attempt without ``cfg``: successful ones took 9-58 on 80 perturbed replans of the
shipped sites, failing ones run to the limit, so it bounds an attempt that cannot plan."""


def replan_rest(
    plan: Plan,
    half: int,
    k: int,
    x_start,
    u_start,
    scenario,
    *,
    cfg: PlannerOptions | None = None,
    extra_knots: int | Sequence[int] = DEFAULT_EXTRA_KNOTS,
    warm: bool = True,
    floor: float = 0.0,
) -> ReplanResult:
    """Plan the rest of half ``half`` of ``plan`` from its knot ``k``, at ``x_start`` with ``u_start`` in force.

    Args:
        plan: the plan in force (its half may have been lengthened by an earlier replan, see
            :func:`splice_half`; ``k`` and ``N_h`` count that half's knots).
        half: 0 (pile -> truck) or 1 (truck -> pile).
        k: the knot of the swap, 0 <= k < N_h; the swap is at t = k Ts in the half.
        x_start: rear-axle state at the swap [x_r (m), y_r (m), theta (rad), gamma (rad)]; theta is
            taken on the branch of the plan's heading at knot k (a wrapped estimate is unwrapped).
        u_start: the command in force at the swap [v (m/s), gdot (rad/s)]: the new half's u_0.
        scenario: the site; obstacles, safety distance and vehicle as :func:`plan_cycle`. The goal is
            where the half ends (its last knot: the site's pose of a cycle's half).
        cfg: planner options (weights, tolerances, IPOPT only); default: :class:`PlannerOptions` with
            the plan's articulation margin and :data:`REPLAN_MAX_ITERATIONS` iterations per attempt.
        extra_knots: knots added, in turn, when ``N_h - k`` do not plan or are too short for the
            distance (an int: one longer attempt; 0 or ``()``: never lengthen).
        warm: start from the plan (its tail; a re-approach when lengthened); False: the planner's
            own reverse-then-forward guess from x_start (a cold solve, for comparison).
        floor: clearance (m) every knot keeps, hard, while the plan regains the safety distance
            (the supervisor's stop margin, say); 0 <= floor <= safety distance. Both by the plan's
            collision model: the outline's kept-out pairs and ``outline_safety_distance`` for a plan
            by the outline, the axle points and ``safety_distance`` for one by the points.

    Returns:
        A :class:`ReplanResult`. A replan that cannot plan returns ``success=False`` with a reason.

    Raises:
        ValueError: naming the argument: ``half``, ``k``, ``x_start``, ``u_start``, ``extra_knots``,
            ``floor`` out of range or not finite, ``cfg.solver`` other than 'ipopt' or 'auto'.
    """
    t_begin = time.perf_counter()
    if half not in range(len(plan.halves)) or isinstance(half, bool):
        raise ValueError(f"half: must be one of the plan's halves 0..{len(plan.halves) - 1}, got {half!r}")
    old = plan.halves[half]
    _check_knot(k, old.N)
    x_start, u_start = _finite_vector("x_start", x_start, 4), _finite_vector("u_start", u_start, 2)
    extras = _extra_knots(extra_knots)
    # The rest keeps what the plan in force keeps (its collision model), whatever cfg's default is.
    outline = plan.collision_model == "outline"
    D = float(scenario.outline_safety_distance if outline else scenario.safety_distance)
    if not (isinstance(floor, (int, float)) and math.isfinite(floor) and 0.0 <= floor <= D):
        raise ValueError(f"floor: must be in [0, the plan's safety distance = {D:g}] m, got {floor!r}")
    cfg = cfg or PlannerOptions(
        max_iterations=REPLAN_MAX_ITERATIONS, tol=REPLAN_TOL, articulation_margin=plan.articulation_margin
    )
    if cfg.solver not in ("auto", "ipopt"):
        raise ValueError(f"cfg.solver: replanning uses 'ipopt' ('auto') only, got {cfg.solver!r}")
    # theta on the plan's branch: the goal's heading is absolute, 2 pi off would be a full turn.
    x_start[2] += 2.0 * np.pi * round((old.x[k, 2] - x_start[2]) / (2.0 * np.pi))
    p, rects, Ts = scenario.vehicle, scenario.rectangles(), plan.Ts
    p_plan = replace(p, gamma_max=p.gamma_max - cfg.articulation_margin) if cfg.articulation_margin else p
    # Where the half ends: the site's pose for a cycle's half, the loading pose for a return's one half.
    goal = np.asarray(old.x[-1], float)
    why_not = _start_infeasible(x_start, u_start, Ts, p_plan, rects, floor, outline)
    reasons, status, iterations, attempts, n = [why_not] if why_not else [], "not solved", None, 0, None
    for n in [] if why_not else sorted({old.N - k + e for e in extras}):
        too_short = _too_short(x_start, u_start, goal, n, Ts, p_plan)
        if too_short:
            reasons.append(f"{n} knots: {too_short}")
            continue
        attempts += 1
        kind = ("tail" if n == old.N - k else "reapproach") if warm else "cold"
        x0, u0 = _guess(kind, old, k, n, x_start, u_start, goal, Ts, p_plan, rects, D, cfg)
        result = _solve(old.name, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, kind == "tail", outline)
        status, iterations = result.status, result.iterations
        if result.success:
            return replace(result, wall_time_s=time.perf_counter() - t_begin, attempts=attempts)
        reasons.append(f"{n} knots: {result.reason}")
    return ReplanResult(
        False,
        None,
        status,
        iterations,
        time.perf_counter() - t_begin,
        n if attempts else None,
        "; ".join(reasons),
        attempts,
    )


def _finite_vector(name: str, value, size: int) -> np.ndarray:
    try:
        out = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {size} numbers, got {value!r}") from None
    if out.shape != (size,) or not np.all(np.isfinite(out)):
        raise ValueError(f"{name}: expected {size} finite numbers, got {np.asarray(value).tolist()}")
    return out


def _extra_knots(extra_knots) -> tuple[int, ...]:
    extras = (extra_knots,) if isinstance(extra_knots, (int, np.integer)) else tuple(extra_knots)
    if not all(isinstance(e, (int, np.integer)) and not isinstance(e, bool) and e >= 0 for e in extras):
        raise ValueError(f"extra_knots: must be non-negative ints, got {extra_knots!r}")
    return (0, *extras)


def _start_infeasible(
    x_start, u_start, Ts, p: VehicleParams, rects: list[Rectangle], floor: float, outline: bool = False
) -> str:
    """Why no n can plan from (x_start, u_start), '' if none is seen; ``p`` has the planning limits.
    x_0 and x_1 = x_0 + Ts f(x_0, u_0) are both fixed by the start, so both must hold."""
    limit = np.array([p.v_max, p.gdot_max])
    if np.any(np.abs(u_start) > limit + _TOL):
        return f"u_start {u_start.tolist()} exceeds the input limits {limit.tolist()}"
    x1 = x_start + Ts * f_rear_batch(x_start[None], u_start[None], p)[0]
    for label, x in (("x_start", x_start), ("the knot after it", x1)):
        if abs(x[3]) > p.gamma_max + _TOL:
            return f"{label} has articulation {x[3]:.4f} rad, beyond the planning limit {p.gamma_max:.4f} rad"
        c = float(knot_clearances(x[None], p, rects, outline)[0])
        if c < floor - _TOL_CLEAR:
            return f"{label} is {c:.3f} m from an obstacle, below the floor {floor:g} m"
    return ""


def _too_short(x_start, u_start, goal, n: int, Ts: float, p: VehicleParams) -> str:
    """Why n knots cannot reach the goal at rest, '' when they might (a necessary condition only):
    the farthest the rear axle goes from |v_0| to rest in n knots, |v| <= v_max, |dv| <= a_max Ts."""
    v0, dv = abs(u_start[0]), p.a_max * Ts
    if v0 > n * dv + _TOL:
        return f"cannot stop from {v0:.2f} m/s in {n * Ts:g} s at a_max = {p.a_max:g} m/s^2"
    reach = Ts * np.minimum.reduce([np.full(n, p.v_max), v0 + np.arange(n) * dv, np.arange(n, 0, -1) * dv]).sum()
    dist = float(np.hypot(*(goal[:2] - x_start[:2])))
    if dist > reach + _TOL:
        return f"the goal is {dist:.2f} m away, at most {reach:.2f} m is reachable in {n * Ts:g} s"
    return ""


def _guess(kind: str, old: PlanHalf, k: int, n: int, x_start, u_start, goal, Ts, p, rects, D, cfg):
    """States (n+1, 4) and inputs (n+1, 2) to start from: 'tail' (the plan's knots k..N_h),
    'reapproach' (brake, then reverse-then-forward) or 'cold' (reverse-then-forward from x_start)."""
    if kind == "tail":  # n = N_h - k: the tail, its offset from x_start fading out over BLEND_KNOTS
        x, u = np.array(old.x[k:], dtype=float), np.array(old.u[k:], dtype=float)
        x += np.clip(1.0 - np.arange(n + 1) / max(1, min(BLEND_KNOTS, n)), 0.0, 1.0)[:, None] * (x_start - x[0])
    elif kind == "reapproach":
        # A model rollout braking at half a_max with the articulation held, then the planner's
        # path from where the machine stands: the manoeuvre a late deviation needs.
        m = min(int(np.ceil(abs(u_start[0]) / (0.5 * p.a_max * Ts))), max(n - 4, 0))
        xs, us = [np.asarray(x_start, float)], []
        for i in range(m):
            us.append(np.array([u_start[0] * (1.0 - i / m), 0.0]))
            xs.append(xs[-1] + Ts * f_rear_batch(xs[-1][None], us[-1][None], p)[0])
        xr, ur = _guess(
            "cold", old, k, n - m, xs[-1], np.zeros(2), goal, Ts, p, rects, D, replace(cfg, guess=REAPPROACH_GUESS)
        )
        x, u = np.vstack([np.reshape(xs[:-1], (-1, 4)), xr]), np.vstack([np.reshape(us, (-1, 2)), ur])
    elif n >= 4:
        x, u, _ = initial_guess(x_start, goal, n, Ts, p, rects, D, cfg.guess)
    else:  # too few knots for a reverse-then-forward path
        x, u = x_start + np.linspace(0.0, 1.0, n + 1)[:, None] * (goal - x_start), np.zeros((n + 1, 2))
    x[0], x[-1] = x_start, goal
    u[0], u[-1] = u_start, 0.0
    return x, u
