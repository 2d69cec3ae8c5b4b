r"""One attempt at the rest of a half from the measured state (issue 13): its program, solve and checks.

The rest of half ``h`` from its knot ``k`` is the half's NLP (4) (:func:`build_half_program`) on
``n`` knots of the same Ts, from the state at the swap to the half's goal pose at rest::

    min   sum_{i=0..n} ||R u_i||^2 + sum_{i=1..n} ||d_i||^2 + w sum_{i=1..n-1} s_i
    s.t.  the half's dynamics, bounds, input-rate limits and lifted rates (eq. 4),
          x_0 = x_start, u_0 = u_start, x_n = goal, u_n = 0,
          sd_m(p_j(x_i)) >= D - s_i,  0 <= s_i <= D - floor (s_i = 0 beyond i = 20),  i = 1..n-1

``sd_m(p_j(x_i))`` is the axle points' signed distance for a plan by the points (``D`` the site's
``safety_distance``) and, for a plan by the outline (issue 25), the outline's rows of the planner
(:mod:`wl_drake.optim.outline_rows`: the frames' and the obstacles' corners, ``D`` the site's
``outline_safety_distance``), one slack per knot over all of its rows. A replan keeps what the plan in
force keeps: an outline plan replanned by the points would put a frame back into the pile's corner.

Slack ``s_i``: x_0, u_0 and so x_1 are fixed, and a machine inside the safety distance D (the plan
keeps exactly D at the pile) or heading into it cannot hold D from x_1 on: hard rows would refuse
such a replan and the supervisor would never be released. With w above the nominal plans' clearance
multipliers (at most 122 on the shipped sites) the slack is zero wherever D can be held; otherwise
the plan regains D (``floor`` hard). It costs no iterations once IPOPT does not scale the objective.

The attempts, their knot counts and warm starts are :func:`wl_drake.planning.replan.replan_rest`'s.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import IpoptSolver

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import (
    ClearanceChunk,
    OutlineChunk,
    chain,
    constrained_pairs,
    drake_warnings_silenced,
    ipopt_options,
    outline_rows,
    solve,
    status_text,
    values,
)
from wl_drake.planning.half_program import build_half_program
from wl_drake.planning.half_solve import add_iterations, iterations_from, solved_half
from wl_drake.planning.outline_check import check_outline, kept_clearance
from wl_drake.planning.plan import PlanHalf, min_frame_clearance, point_clearances, verify_half

RECOVERY_WEIGHT = 1.0e3
"""Exact-penalty weight w of the clearance slack (cost per m and knot)."""

RECOVERY_KNOTS = 20
"""Knots after the swap (4 s at Ts = 0.2) in which the plan may regain D; beyond, D is hard (unlimited,
re-approaches cut 0.12 m into D near the goal, local optima; 15 failed recoveries from 0.4 m inside)."""

REPLAN_IPOPT = {"constr_viol_tol": 1e-8, "nlp_scaling_max_gradient": 1e4}
"""IPOPT options beneath ``cfg.ipopt_overrides``. ``constr_viol_tol``: at 1e-4 it passed Euler defects of 2e-5
(the check wants 1e-6). ``nlp_scaling_max_gradient``: w scaled the cost by 0.1, doubling the iterations."""
NEAR_OPTIMAL_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-3}
"""Added from the plan's tail clear of D: the adaptive barrier opened at mu = 1, off the warm start's
active bounds (median replan -25 %); from a guess inside D it failed 8 recoveries of 12."""

SCREEN_DISTANCE = 3.0
"""Rows only for obstacles within D + this (m) of a binding's guess: the far ones cost a sixth of the
time and never bind; the result is checked against every obstacle."""
OUTLINE_SCREEN_DISTANCE = 0.5
"""The same for the outline's (part, obstacle) pairs (m): eight rows a pair, so the screen decides a
replan's cost (docs/safety.md: a third of the CPU time at 3 m). A result that comes nearer than D to a
left-out pair is solved again with every pair, from itself (:func:`_solve`)."""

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


class _Slacked:
    """Rows of k knots plus each knot's slack, ``row(x_i) + s_i``, over a chunk of the planner's rows (the
    class it is mixed into: its ``evaluate``, ``nout`` and ``sparsity``). Variables: x of the k knots
    (4 k), then their slacks (k)."""

    def _add_slack_sparsity(self) -> None:
        rows = self.nout // self.k
        self.sparsity = self.sparsity + [(row, 4 * self.k + row // rows) for row in range(self.nout)]

    def __call__(self, z):
        k, rows = self.k, self.nout // self.k
        zv = values(z)
        sd, J = self.evaluate(zv[: 4 * k], z.dtype == object)
        value = sd + np.repeat(zv[4 * k :], rows)
        if J is None:
            return value
        slack = np.repeat(np.eye(k), rows, axis=0)  # row r of knot i: + s_i
        return chain(z, value, np.hstack([J, slack]))


class _SoftClearance(_Slacked, ClearanceChunk):
    """The planner's clearance rows of k knots plus each knot's slack: ``sd(x_i) + s_i``. Output order:
    knot, point, obstacle."""

    def __init__(self, k: int, p: VehicleParams, obstacles: list[Rectangle]):
        super().__init__(k, p, obstacles)
        self._add_slack_sparsity()


class _SoftOutline(_Slacked, OutlineChunk):
    """The planner's outline rows of k knots plus each knot's slack: ``row(x_i) + s_i``. Output order: knot,
    pair, row."""

    def __init__(self, k: int, p: VehicleParams, obstacles: list[Rectangle], pairs: list[tuple[int, int]]):
        super().__init__(k, p, obstacles, pairs)
        self._add_slack_sparsity()


def knot_clearances(x, p: VehicleParams, rects: list[Rectangle], outline: bool) -> np.ndarray:
    """Each knot's clearance (N+1,) (m) by the plan's model: the exact distance of the outline's kept-out
    pairs (``outline``) or the axle points'."""
    if not rects:
        return np.full(len(x), np.inf)
    return kept_clearance(x, p, rects) if outline else point_clearances(x, p, rects).min(axis=1)


def _units(x0, p, rects: list[Rectangle], outline: bool) -> tuple[list, np.ndarray]:
    """What one slack row guards, and its clearance along the guess (U, n+1) (m): the (part, obstacle)
    pairs by their vertex rows for the outline, the obstacles by the axle points otherwise."""
    if outline:
        pairs = constrained_pairs(rects)
        rows, _ = outline_rows(x0, p, rects, pairs, gradient=False)  # (n+1, P, 8)
        return pairs, rows.min(axis=2).T
    return list(rects), np.stack([point_clearances(x0, p, [r]).min(axis=1) for r in rects])


def _solve(name: str, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, tail: bool, outline: bool = False) -> ReplanResult:
    """One attempt from the guess (x0, u0), ``tail``: the plan's; ``outline``: the rows and checks by the
    machine's outline (``D`` its distance); ``wall_time_s``: the solve's alone (both solves' when the
    outline's screened result is solved again with every pair)."""
    screen = OUTLINE_SCREEN_DISTANCE if outline else SCREEN_DISTANCE
    run = _run(name, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, tail, outline, screen)
    new, result, problems, pruned, spent = run
    if (
        outline
        and pruned
        and result.is_success()
        and problems
        and all(q.startswith(("outline", "clearance")) for q in problems)
    ):
        first = new.iterations
        new, result, problems, _, again = _run(name, new.x, new.u, Ts, p, p_plan, rects, D, floor, cfg, True, True)
        spent += again
        its = add_iterations(first, new.iterations)
        new = replace(new, solve_time_s=spent, iterations=its)
    status, iterations, n = status_text(result), new.iterations, new.N
    if not result.is_success() or problems:
        return ReplanResult(
            False, None, status, iterations, spent, n, f"solver {status}" + (f", {problems[0]}" if problems else "")
        )
    clear = knot_clearances(new.x, p, rects, outline)
    return ReplanResult(True, new, status, iterations, spent, n, recovery_knots=int(np.sum(clear < D - _TOL_CLEAR)))


def _run(name, x0, u0, Ts, p, p_plan, rects, D, floor, cfg, tail, outline, screen=math.inf):
    """One solve of the rest's program from (x0, u0) with rows for the units within D + ``screen`` (m) of
    it: (the half, the solver's result, the checks' problems, whether a unit was left out, solve time (s))."""
    n, x_start, u_start, goal = len(x0) - 1, x0[0], u0[0], x0[-1]
    problem = build_half_program(x_start, goal, n, Ts, p_plan, [], D, cfg, u_start=u_start)
    prog = problem.prog
    # x_0 and u_0 are fixed; a plan's knot may sit on a bound to IPOPT's tolerance (gamma = -0.40000001),
    # and a fixed value 1e-8 outside its box makes the program infeasible before the first iteration.
    _unbound(prog, np.concatenate([problem.X[0], problem.U[0]]))
    S = prog.NewContinuousVariables(n - 1 if rects and n > 1 else 0, "s")
    pruned = False
    s_max = np.where(np.arange(1, len(S) + 1) <= RECOVERY_KNOTS, D - floor, 0.0)
    if len(S):
        prog.AddBoundingBoxConstraint(np.zeros(n - 1), s_max, S)
        prog.AddLinearCost(np.full(n - 1, RECOVERY_WEIGHT), 0.0, S)
        step = max(1, cfg.knots_per_binding)
        units, per_unit = _units(x0, p_plan, rects, outline)  # (U, n+1)
        for i0 in range(1, n, step):
            kk = min(step, n - i0)
            near = [u for u, c in zip(units, per_unit[:, i0 : i0 + kk].min(axis=1), strict=True) if c < D + screen]
            pruned = pruned or len(near) < len(units)
            if not near:
                continue
            chunk = _SoftOutline(kk, p_plan, rects, near) if outline else _SoftClearance(kk, p_plan, near)
            b = prog.AddConstraint(
                chunk,
                np.full(chunk.nout, D),
                np.full(chunk.nout, np.inf),
                np.concatenate([problem.X[i0 : i0 + kk].ravel(), S[i0 - 1 : i0 - 1 + kk]]),
                description=f"clearance[{i0}:{i0 + kk}]",
            )
            if cfg.declare_sparsity:
                b.evaluator().SetGradientSparsityPattern(chunk.sparsity)
    guess, short = np.zeros(prog.num_vars()), D - per_unit[:, 1:n].min(axis=0) if len(S) else np.zeros(0)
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
        iterations = iterations_from(out_file)

    x, u = result.GetSolution(problem.X), result.GetSolution(problem.U)
    rates = np.concatenate([u.ravel() * np.tile(cfg.R, n + 1), (np.diff(u, axis=0) * cfg.R_d).ravel()])
    new = solved_half(
        name,
        Ts,
        result,
        problem,
        solve_time_s=solve_time,
        iterations=iterations,
        cost=float(rates @ rates),
        min_clearance_m=float(point_clearances(x, p, rects).min()) if rects else math.inf,  # the axle points'
        min_frame_clearance_m=min_frame_clearance(x, p, rects),
    )
    problems = _violations(new, x_start, u_start, goal, p, rects, D, floor, outline)
    return new, result, problems, pruned, solve_time


def _unbound(prog, variables) -> None:
    """Lift the box bounds on ``variables`` from every bounding box that holds more variables than they."""
    ids = {v.get_id() for v in variables}
    for b in prog.bounding_box_constraints():
        hit = np.array([v.get_id() in ids for v in b.variables()])
        if hit.any() and len(hit) > len(ids):
            lb, ub = b.evaluator().lower_bound().copy(), b.evaluator().upper_bound().copy()
            lb[hit], ub[hit] = -np.inf, np.inf
            b.evaluator().set_bounds(lb, ub)


def _violations(new: PlanHalf, x_start, u_start, goal, p, rects, D, floor: float, outline: bool = False) -> list[str]:
    """The checks of :func:`verify_half` that apply to a rest, against the machine's limits. Not
    checked: u_0 = 0 (it is u_start), one cusp reversing first (the rest may be past its cusp), D in
    the first RECOVERY_KNOTS (there the floor (m): the plan may be regaining D). ``outline``: the
    clearances by the outline, at the knots and between them (:func:`check_outline`)."""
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
    if outline and rects:
        need = np.where(np.arange(len(new.x)) <= RECOVERY_KNOTS, floor, D)
        out += check_outline(new.t, new.x, new.u, p, rects, D, floor=need).problems[:1]
    clear = knot_clearances(new.x, p, rects, outline)
    if clear.min() < floor - _TOL_CLEAR:
        out.append(f"clearance {clear.min():.3f} m < floor {floor:g} m")
    if clear[RECOVERY_KNOTS + 1 :].min(initial=np.inf) < D - _TOL_CLEAR:
        out.append(f"clearance {clear[RECOVERY_KNOTS + 1 :].min():.3f} m < {D:g} m after the recovery")
    return out
