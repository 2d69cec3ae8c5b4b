r"""Replanning the rest of a half from the measured state (issue 13), warm-started from the plan in force.

The rest of half ``h`` from its knot ``k`` is the half's NLP (4) (:func:`build_half_program`) on
``n`` knots of the same Ts, from the state at the swap to the half's goal pose at rest::

    min   sum_{i=0..n} ||R u_i||^2 + sum_{i=1..n} ||d_i||^2 + w sum_{i=1..n-1} s_i
    s.t.  the half's dynamics, bounds, input-rate limits and lifted rates (eq. 4),
          x_0 = x_start, u_0 = u_start, x_n = goal, u_n = 0,
          sd_m(p_j(x_i)) >= D - s_i,  0 <= s_i <= D - floor (s_i = 0 beyond i = 20),  i = 1..n-1

``u_start``: the command in force at the swap (reference and rate limit continuous across it).
``n = N_h - k`` first (``N_h``: the half's knots), longer when that does not plan.

Slack ``s_i``: x_0, u_0 and so x_1 are fixed, and a machine inside the safety distance D (the plan
keeps exactly D at the pile) or heading into it cannot hold D from x_1 on: hard rows would refuse
such a replan and the supervisor would never be released. With w above the nominal plans' clearance
multipliers (at most 122 on the shipped sites) the slack is zero wherever D can be held; otherwise
the plan regains D (``floor`` hard). It costs no iterations once IPOPT does not scale the objective.

Warm start: the plan's tail shifted to x_start; by Bellman's principle a replan from the planned state
reproduces it (tests/planning/test_replan.py). A lengthened rest starts from a re-approach (brake, then reverse-
then-forward): the time-stretched tail, no room for the manoeuvre a late deviation needs, took 150-300
IPOPT iterations or failed where this took 17-46.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import IpoptSolver

from wl_drake.model import Rectangle, VehicleParams, f_rear_batch
from wl_drake.optim import ClearanceChunk, chain, drake_warnings_silenced, ipopt_options, solve, status_text, values
from wl_drake.planning.initial_guess import GuessConfig, initial_guess
from wl_drake.planning.plan import Plan, PlanHalf, driving_direction, point_clearances, verify_half
from wl_drake.planning.planner import PlannerOptions, _iterations_from, build_half_program

DEFAULT_EXTRA_KNOTS = (25, 50)
"""Knots added, in turn, when the rest does not plan in its own knots (5 s, 10 s at Ts = 0.2)."""

RECOVERY_WEIGHT = 1.0e3
"""Exact-penalty weight w of the clearance slack (cost per m and knot)."""

RECOVERY_KNOTS = 20
"""Knots after the swap (4 s at Ts = 0.2) in which the plan may regain D; beyond, D is hard (unlimited,
re-approaches cut 0.12 m into D near the goal, local optima; 15 failed recoveries from 0.4 m inside)."""

BLEND_KNOTS = 10
"""Knots over which the warm start's offset from the old tail fades to zero (2 s at Ts = 0.2)."""

REAPPROACH_GUESS = GuessConfig(
    back_distances=(3.0, 5.0, 7.0, 9.0, 12.0),
    back_angles_deg=tuple(range(-60, 61, 30)),
    turn_headings_deg=tuple(range(-90, 91, 30)),
)
"""The re-approach's grid: 175 candidates, the planner's 1309 (its search counts: 0.13 s, not 1 s)."""

REPLAN_IPOPT = {"constr_viol_tol": 1e-8, "nlp_scaling_max_gradient": 1e4}
"""IPOPT options beneath ``cfg.ipopt_overrides``. ``constr_viol_tol``: at 1e-4 it passed Euler defects of 2e-5
(the check wants 1e-6). ``nlp_scaling_max_gradient``: w scaled the cost by 0.1, doubling the iterations."""
NEAR_OPTIMAL_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-3}
"""Added from the plan's tail clear of D: the adaptive barrier opened at mu = 1, off the warm start's
active bounds (median replan -25 %); from a guess inside D it failed 8 recoveries of 12."""

SCREEN_DISTANCE = 3.0
"""Rows only for obstacles within D + this (m) of a binding's guess: the far ones cost a sixth of the
time and never bind; the result is checked against every obstacle."""
REPLAN_TOL = 1e-2
"""IPOPT's tol without ``cfg`` (the planner's: 1e-4): 7 % fewer iterations, within 0.6 mm of the plan's tail."""

REPLAN_MAX_ITERATIONS = 80
"""IPOPT's limit per attempt without ``cfg``: successful ones took 9-58 on 80 perturbed replans of the
shipped sites, failing ones run to the limit, so it bounds an attempt that cannot plan."""

_TOL_CLEAR, _TOL = 1e-3, 1e-6  # m; dynamics, endpoints, bounds: as HalfCheck.violations


@dataclass
class ReplanResult:
    """The outcome of :func:`replan_rest`; a failure carries no half (the caller keeps the plan in force)."""

    success: bool
    half: PlanHalf | None
    """The rest of the half, knots 0..n, t = 0 at the swap (s); None on failure."""
    status: str
    """The solver's status of the last attempt, or 'not solved' when none ran."""
    iterations: int | None
    """IPOPT iterations of the last attempt (None when none ran)."""
    wall_time_s: float
    """Wall time of the whole replan: every attempt with its program, guess and checks (s)."""
    knots: int | None
    """Intervals n of the new half (of the last attempt on failure; None when none ran)."""
    reason: str = ""
    """Why the replan failed, per knot count tried, '; '-separated ('' on success)."""
    attempts: int = 0
    """Solver runs (knot counts skipped as too short for the distance are not run)."""
    recovery_knots: int = 0
    """Knots closer than the safety distance (never below ``floor``, none beyond RECOVERY_KNOTS):
    > 0 only when D cannot be held from the start (inside it, or heading into it)."""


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
        scenario: the site; goal pose, obstacles, safety distance and vehicle as :func:`plan_cycle`.
        cfg: planner options (weights, tolerances, IPOPT only); default: :class:`PlannerOptions` with
            the plan's articulation margin and :data:`REPLAN_MAX_ITERATIONS` iterations per attempt.
        extra_knots: knots added, in turn, when ``N_h - k`` do not plan or are too short for the
            distance (an int: one longer attempt; 0 or ``()``: never lengthen).
        warm: start from the plan (its tail; a re-approach when lengthened); False: the planner's
            own reverse-then-forward guess from x_start (a cold solve, for comparison).
        floor: clearance (m) every knot keeps, hard, while the plan regains the safety distance
            (the supervisor's stop margin, say); 0 <= floor <= safety distance.

    Returns:
        A :class:`ReplanResult`. A replan that cannot plan returns ``success=False`` with a reason.

    Raises:
        ValueError: naming the argument: ``half``, ``k``, ``x_start``, ``u_start``, ``extra_knots``,
            ``floor`` out of range or not finite, ``cfg.solver`` other than 'ipopt'.
    """
    t_begin = time.perf_counter()
    if half not in (0, 1) or isinstance(half, bool):
        raise ValueError(f"half: must be 0 or 1, got {half!r}")
    old = plan.halves[half]
    _check_knot(k, old.N)
    x_start, u_start = _finite_vector("x_start", x_start, 4), _finite_vector("u_start", u_start, 2)
    extras = _extra_knots(extra_knots)
    D = float(scenario.safety_distance)
    if not (isinstance(floor, (int, float)) and math.isfinite(floor) and 0.0 <= floor <= D):
        raise ValueError(f"floor: must be in [0, safety_distance = {D:g}] m, got {floor!r}")
    cfg = cfg or PlannerOptions(
        max_iterations=REPLAN_MAX_ITERATIONS, tol=REPLAN_TOL, articulation_margin=plan.articulation_margin
    )
    if cfg.solver != "ipopt":
        raise ValueError(f"cfg.solver: replanning uses 'ipopt' only, got {cfg.solver!r}")
    # theta on the plan's branch: the goal's heading is absolute, 2 pi off would be a full turn.
    x_start[2] += 2.0 * np.pi * round((old.x[k, 2] - x_start[2]) / (2.0 * np.pi))
    p, rects, Ts = scenario.vehicle, scenario.rectangles(), plan.Ts
    p_plan = replace(p, gamma_max=p.gamma_max - cfg.articulation_margin) if cfg.articulation_margin else p
    goal = np.asarray((scenario.unloading_pose, scenario.loading_pose)[half], float)
    why_not = _start_infeasible(x_start, u_start, Ts, p_plan, rects, floor)
    reasons, status, iterations, attempts, n = [why_not] if why_not else [], "not solved", None, 0, None
    for n in [] if why_not else sorted({old.N - k + e for e in extras}):
        too_short = _too_short(x_start, u_start, goal, n, Ts, p_plan)
        if too_short:
            reasons.append(f"{n} knots: {too_short}")
            continue
        attempts += 1
        kind = ("tail" if n == old.N - k else "reapproach") if warm else "cold"
        x0, u0 = _guess(kind, old, k, n, x_start, u_start, goal, Ts, p_plan, rects, D, cfg)
        result = _solve(old.name, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, kind == "tail")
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


def _check_knot(k, N: int) -> None:
    if not (isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 0 <= k < N):
        raise ValueError(f"k: must be an int knot index in [0, {N}) (the half's knots), got {k!r}")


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


def _start_infeasible(x_start, u_start, Ts, p: VehicleParams, rects: list[Rectangle], floor: float) -> str:
    """Why no n can plan from (x_start, u_start), '' if none is seen; ``p`` has the planning limits.
    x_0 and x_1 = x_0 + Ts f(x_0, u_0) are both fixed by the start, so both must hold."""
    limit = np.array([p.v_max, p.gdot_max])
    if np.any(np.abs(u_start) > limit + _TOL):
        return f"u_start {u_start.tolist()} exceeds the input limits {limit.tolist()}"
    x1 = x_start + Ts * f_rear_batch(x_start[None], u_start[None], p)[0]
    for label, x in (("x_start", x_start), ("the knot after it", x1)):
        if abs(x[3]) > p.gamma_max + _TOL:
            return f"{label} has articulation {x[3]:.4f} rad, beyond the planning limit {p.gamma_max:.4f} rad"
        c = float(point_clearances(x[None], p, rects).min()) if rects else math.inf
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


class _SoftClearance(ClearanceChunk):
    """The planner's clearance rows of k knots plus each knot's slack: ``sd(x_i) + s_i``. Variables:
    x of the k knots (4 k), then their slacks (k). Output order: knot, point, obstacle."""

    def __init__(self, k: int, p: VehicleParams, obstacles: list[Rectangle]):
        super().__init__(k, p, obstacles)
        self.sparsity = self.sparsity + [(row, 4 * k + row // (3 * len(obstacles))) for row in range(self.nout)]

    def __call__(self, z):
        k, rows = self.k, self.nout // self.k
        zv = values(z)
        sd, J = self.evaluate(zv[: 4 * k], z.dtype == object)
        value = sd + np.repeat(zv[4 * k :], rows)
        if J is None:
            return value
        slack = np.repeat(np.eye(k), rows, axis=0)  # row r of knot i: + s_i
        return chain(z, value, np.hstack([J, slack]))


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


def _solve(name: str, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, tail: bool) -> ReplanResult:
    """One attempt from the guess (x0, u0), ``tail``: the plan's; ``wall_time_s``: the solve's alone."""
    n, x_start, u_start, goal = len(x0) - 1, x0[0], u0[0], x0[-1]
    problem = build_half_program(x_start, goal, n, Ts, p_plan, [], D, cfg, u_start=u_start)
    prog = problem.prog
    # x_0 and u_0 are fixed; a plan's knot may sit on a bound to IPOPT's tolerance (gamma = -0.40000001),
    # and a fixed value 1e-8 outside its box makes the program infeasible before the first iteration.
    _unbound(prog, np.concatenate([problem.X[0], problem.U[0]]))
    S = prog.NewContinuousVariables(n - 1 if rects and n > 1 else 0, "s")
    s_max = np.where(np.arange(1, len(S) + 1) <= RECOVERY_KNOTS, D - floor, 0.0)
    if len(S):
        prog.AddBoundingBoxConstraint(np.zeros(n - 1), s_max, S)
        prog.AddLinearCost(np.full(n - 1, RECOVERY_WEIGHT), 0.0, S)
        step = max(1, cfg.knots_per_binding)
        per_obstacle = np.stack([point_clearances(x0, p_plan, [r]).min(axis=1) for r in rects])  # (M, n+1)
        for i0 in range(1, n, step):
            kk = min(step, n - i0)
            if not (
                near := [
                    r
                    for r, c in zip(rects, per_obstacle[:, i0 : i0 + kk].min(axis=1), strict=True)
                    if c < D + SCREEN_DISTANCE
                ]
            ):
                continue
            chunk = _SoftClearance(kk, p_plan, near)
            b = prog.AddConstraint(
                chunk,
                np.full(chunk.nout, D),
                np.full(chunk.nout, np.inf),
                np.concatenate([problem.X[i0 : i0 + kk].ravel(), S[i0 - 1 : i0 - 1 + kk]]),
                description=f"clearance[{i0}:{i0 + kk}]",
            )
            if cfg.declare_sparsity:
                b.evaluator().SetGradientSparsityPattern(chunk.sparsity)
    guess, short = np.zeros(prog.num_vars()), D - per_obstacle[:, 1:n].min(axis=0) if len(S) else np.zeros(0)
    prog.SetDecisionVariableValueInVector(S, np.clip(short, 0.0, s_max), guess)
    extra = NEAR_OPTIMAL_IPOPT if tail and short.max(initial=-1.0) <= 0.0 else {}
    prog.SetDecisionVariableValueInVector(problem.X, x0, guess)
    prog.SetDecisionVariableValueInVector(problem.U, u0, guess)
    prog.SetDecisionVariableValueInVector(problem.D, (u0[1:] - u0[:-1]) * np.asarray(cfg.R_d, float), guess)

    with tempfile.TemporaryDirectory() as tmp:
        out_file = os.path.join(tmp, "ipopt.out")
        options = ipopt_options(
            tol=cfg.tol,
            max_iter=int(cfg.max_iterations),
            output_file=out_file,
            file_print_level=3,
            **{**REPLAN_IPOPT, **extra, **cfg.ipopt_overrides},
        )
        t0 = time.perf_counter()
        with drake_warnings_silenced():  # a failure is reported once, in the result
            result = solve(IpoptSolver(), prog, guess, options)
        solve_time = time.perf_counter() - t0
        iterations = _iterations_from(out_file)

    x, u, status = result.GetSolution(problem.X), result.GetSolution(problem.U), status_text(result)
    rates = np.concatenate([u.ravel() * np.tile(cfg.R, n + 1), (np.diff(u, axis=0) * cfg.R_d).ravel()])
    clear = point_clearances(x, p, rects).min(axis=1) if rects else np.full(n + 1, np.inf)
    new = PlanHalf(
        name=name,
        t=np.arange(n + 1) * Ts,
        x=x,
        u=u,
        direction=driving_direction(u[:, 0]),
        solver=result.get_solver_id().name(),
        status=status,
        solve_time_s=solve_time,
        iterations=iterations,
        cost=float(rates @ rates),
        min_clearance_m=float(clear.min()),
        min_footprint_clearance_m=float("nan"),
    )  # reported only, and 90 ms of a replan: not computed
    problems = _violations(new, x_start, u_start, goal, p, rects, D, floor)
    if not result.is_success() or problems:
        return ReplanResult(
            False,
            None,
            status,
            iterations,
            solve_time,
            n,
            f"solver {status}" + (f", {problems[0]}" if problems else ""),
        )
    return ReplanResult(
        True, new, status, iterations, solve_time, n, recovery_knots=int(np.sum(clear < D - _TOL_CLEAR))
    )


def _unbound(prog, variables) -> None:
    """Lift the box bounds on ``variables`` from every bounding box that holds more variables than they."""
    ids = {v.get_id() for v in variables}
    for b in prog.bounding_box_constraints():
        hit = np.array([v.get_id() in ids for v in b.variables()])
        if hit.any() and len(hit) > len(ids):
            lb, ub = b.evaluator().lower_bound().copy(), b.evaluator().upper_bound().copy()
            lb[hit], ub[hit] = -np.inf, np.inf
            b.evaluator().set_bounds(lb, ub)


def _violations(new: PlanHalf, x_start, u_start, goal, p, rects, D, floor: float) -> list[str]:
    """The checks of :func:`verify_half` that apply to a rest, against the machine's limits. Not
    checked: u_0 = 0 (it is u_start), one cusp reversing first (the rest may be past its cusp), D in
    the first RECOVERY_KNOTS (there the floor (m): the plan may be regaining D)."""
    check = verify_half(new, x_start, goal, p, rects, D)
    end = max(
        np.abs(new.x[0] - x_start).max(),
        np.abs(new.x[-1] - goal).max(),
        np.abs(new.u[0] - u_start).max(),
        np.abs(new.u[-1]).max(),
    )
    out = []
    if check.dynamics_residual > _TOL:
        out.append(f"dynamics residual {check.dynamics_residual:.2e} > {_TOL:g}")
    if end > _TOL:
        out.append(f"endpoint error {end:.2e} > {_TOL:g}")
    if max(check.bound_excess, check.rate_excess) > _TOL:
        out.append(f"bounds exceeded by {max(check.bound_excess, check.rate_excess):.2e}")
    clear = point_clearances(new.x, p, rects).min(axis=1) if rects else np.full(len(new.x), np.inf)
    if clear.min() < floor - _TOL_CLEAR:
        out.append(f"clearance {clear.min():.3f} m < floor {floor:g} m")
    if clear[RECOVERY_KNOTS + 1 :].min(initial=np.inf) < D - _TOL_CLEAR:
        out.append(f"clearance {clear[RECOVERY_KNOTS + 1 :].min():.3f} m < {D:g} m after the recovery")
    return out


def splice(plan: Plan, half: int, k: int, new_half: PlanHalf) -> Plan:
    """``plan`` with half ``half`` made of its knots 0..k-1 followed by ``new_half`` (the swap at
    ``half_start(half) + k Ts``).

    A ``new_half`` of other than ``N_h - k`` intervals changes the half's length: a lengthened half
    ends later, and the halves after it start that much later (the :class:`Plan`'s timeline follows
    its halves' own knot counts).

    Raises:
        ValueError: naming ``half``, ``k`` or ``new_half`` (:func:`splice_half`).
    """
    spliced = splice_half(plan, half, k, new_half)
    return replace(plan, halves=[spliced if i == half else h for i, h in enumerate(plan.halves)])


def splice_half(plan: Plan, half: int, k: int, new_half: PlanHalf) -> PlanHalf:
    """Half ``half`` of ``plan`` as its knots 0..k-1 followed by ``new_half``, on its own time base.

    ``k + new_half.N`` intervals, t = 0, Ts, ... local to the half (s): the swap is at t = k Ts and
    the half ends at (k + new_half.N) Ts, later than N Ts when the replan lengthened it, and the
    next half starts that much later. Solver fields, cost and clearances are ``new_half``'s (what is
    still ahead). Between knots k-1 and k the state jumps by the deviation the replan corrected: the
    result is the record of the plan in force, not a plan to re-verify.

    Raises:
        ValueError: naming ``half``, ``k`` or ``new_half`` (a Ts other than the plan's).
    """
    if half not in (0, 1) or isinstance(half, bool):
        raise ValueError(f"half: must be 0 or 1, got {half!r}")
    old = plan.halves[half]
    _check_knot(k, old.N)
    if abs(new_half.Ts - plan.Ts) > 1e-9 * plan.Ts:
        raise ValueError(f"new_half: its Ts = {new_half.Ts:g} s differs from the plan's {plan.Ts:g} s")
    x, u = np.vstack([old.x[:k], new_half.x]), np.vstack([old.u[:k], new_half.u])
    return replace(
        new_half,
        t=np.arange(len(x)) * plan.Ts,
        x=x,
        u=u,
        direction=driving_direction(u[:, 0]),
        status=f"spliced at knot {k}: {new_half.status}",
    )
