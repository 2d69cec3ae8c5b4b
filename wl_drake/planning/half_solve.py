r"""Running a half's program: the solver of :class:`PlannerOptions` from a guess, its iteration count
read from the solver's output file (Drake's IPOPT and SNOPT details carry none), and the half it found."""

from __future__ import annotations

import os
import re
import tempfile
import time

import numpy as np
from pydrake.solvers import CommonSolverOption, IpoptSolver, SnoptSolver

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import (
    constrained_pairs,
    drake_warnings_silenced,
    ipopt_options,
    outline_rows,
    snopt_options,
    solve,
    status_text,
)
from wl_drake.planning.half_program import HalfProblem, PlannerOptions
from wl_drake.planning.plan import PlanHalf, driving_direction

WARM_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-3}
"""IPOPT options of a warm start: the adaptive barrier opens at mu = 0.1, off the previous solution's
active bounds (a free-time half warm from its own solution: 53 iterations with these, 146-168 without)."""

PAIR_MET_TOLERANCE = 1e-4
"""How far (m) below its distance a row of a pruned solution may lie and the pair still count as kept
(:func:`solve_pruned`'s ``keeps``). SNOPT's feasibility tolerance is relative (1e-6 of the row's size):
with 1e-6 here a row the program kept, at D - 1.6e-6, was counted as a pair met and the quarry's truck ->
pile after a -y move solved three more times, 0.35 s of its 0.73 s (2026-12-24). The resampling keeps
``resample_margin`` (2 cm) beyond D and the verifier 1e-3 m."""

_ITER_RE = re.compile(r"Number of Iterations\.*:\s*(\d+)|No\. of major iterations\s+(\d+)")
"""IPOPT's iteration count, or SNOPT's major iterations, in the solver's output file."""


def iterations_from(output_file: str) -> int | None:
    """The last iteration count in a solver's output file; None when it has none or is missing."""
    try:
        with open(output_file) as f:
            m = _ITER_RE.findall(f.read())
    except OSError:
        return None
    return int(next(g for g in m[-1] if g)) if m else None


def solved_half(name: str, Ts: float, result, problem: HalfProblem, **figures) -> PlanHalf:
    """The :class:`PlanHalf` of a solved half program (the planner's and a replan's): its knots, inputs,
    driving direction and the solver's record; ``figures``: what the caller measured of it (solve time,
    iterations, cost, clearances)."""
    x, u = result.GetSolution(problem.X), result.GetSolution(problem.U)
    n = len(x) - 1
    return PlanHalf(
        name=name,
        t=np.arange(n + 1) * Ts,
        x=x,
        u=u,
        direction=driving_direction(u[:, 0]),
        solver=result.get_solver_id().name(),
        status=status_text(result),
        **figures,
    )


def add_iterations(a, b):
    """Sum of two iteration counts, None when either is unknown."""
    return None if a is None or b is None else a + b


def solve_from(problem: HalfProblem, x0, u0, h0: float, cfg: PlannerOptions, extra: dict):
    """Solve a half's program from states x0, inputs u0 (the rates d from them) and interval h0:
    (result, wall time (s), iterations or None)."""
    prog = problem.prog
    guess = np.zeros(prog.num_vars())
    prog.SetDecisionVariableValueInVector(problem.X, x0, guess)
    prog.SetDecisionVariableValueInVector(problem.U, u0, guess)
    prog.SetDecisionVariableValueInVector(problem.D, (u0[1:] - u0[:-1]) * np.asarray(cfg.R_d, float), guess)
    if problem.H is not None:
        h0 = np.asarray(h0, float)
        if h0.size not in (1, problem.H.size):  # a guess's intervals per gear, the program's one interval
            h0 = h0.mean()
        h0 = np.clip(np.broadcast_to(h0, problem.H.shape), *cfg.knot_interval_bounds)
        prog.SetDecisionVariableValueInVector(problem.H, h0, guess)
    return run_solver(prog, guess, cfg, extra)


def solve_pruned(problem: HalfProblem, guess, cfg: PlannerOptions, extra: dict, every, keeps):
    """Solve a program with rows left out (``problem.pruned``) from ``guess`` (x0, u0, h0), and again where
    that falls short. A solution that came nearer than the distance to a left-out pair (``keeps(result,
    problem)`` is False) is solved again with the rows near the guess or near it (``every(paths)`` builds
    that program, the rows kept by the same radius about the states ``paths``, (m, N+1, 4)): the pair it
    met is then in, and the rows far from both stay out. From itself first, the local optimum it is near
    (from the guess, two quarry placements of the reachability grid landed in other optima, 89 + 87 and
    84 + 82 knots against 80 + 79 and 84 + 72), then from the guess (the quarry's first shift cycle: from
    its solution SNOPT ended infeasible, from the guess it solved in 24 iterations, 2.4 s in all where
    every row took 3.5 s, 2026-12-24). Then with every row (``every()``): from the last solution, and
    from the guess when that fails or the pruned program did (the rows left out may be what the solver
    lacked on its way: the quarry's truck at (-3, -4, +0.5) plans so, 2026-12-24). (result, the program
    it is of, wall time (s) and iterations summed over the solves, None when one is unknown)."""
    result, spent, its = solve_from(problem, *guess, cfg, extra)
    if result.is_success() and keeps(result, problem):
        return result, problem, spent, its
    if result.is_success():
        near = every(np.stack([guess[0], result.GetSolution(problem.X)]))
        for start, options in [(_solution_of(result, problem, guess[2]), WARM_IPOPT), (tuple(guess), extra)]:
            again, more_s, more = solve_from(near, *start, cfg, options)
            spent, its = spent + more_s, add_iterations(its, more)
            if again.is_success() and keeps(again, near):
                return again, near, spent, its
            result, problem = (again, near) if again.is_success() else (result, problem)
    starts = [_solution_of(result, problem, guess[2])] if result.is_success() else []
    problem = every()
    for start, options in [(s, WARM_IPOPT) for s in starts] + [(tuple(guess), extra)]:
        result, more_s, more = solve_from(problem, *start, cfg, options)
        spent, its = spent + more_s, add_iterations(its, more)
        if result.is_success():
            break
    return result, problem, spent, its


def pairs_kept(x: np.ndarray, p: VehicleParams, obstacles: list[Rectangle], lower) -> bool:
    """No interior knot of the states ``x`` (N+1, 4) has a frame or a kept bucket nearer an obstacle than
    ``lower`` (m; a number, or per interior knot (N-1, 1, 1)) by more than :data:`PAIR_MET_TOLERANCE`:
    :func:`solve_pruned`'s ``keeps`` for the outline's rows."""
    rows, _ = outline_rows(x[1:-1], p, obstacles, constrained_pairs(obstacles), gradient=False)
    return not np.any(rows < np.asarray(lower, float) - PAIR_MET_TOLERANCE)


def _solution_of(result, problem: HalfProblem, h0):
    """(states, inputs, interval) of a solved half's program, to start another solve from."""
    h = result.GetSolution(problem.H) if problem.H is not None else h0
    return result.GetSolution(problem.X), result.GetSolution(problem.U), h


def run_solver(prog, guess, cfg: PlannerOptions, extra: dict):
    """Solve ``prog`` from ``guess`` with ``cfg``'s solver, IPOPT's options ``extra`` beneath
    ``cfg.ipopt_overrides``: (result, wall time (s), iterations or None)."""
    with tempfile.TemporaryDirectory() as tmp:
        name = cfg.solver_name()
        if name == "ipopt":
            solver, out_file = IpoptSolver(), os.path.join(tmp, "ipopt.out")
            options = ipopt_options(
                tol=cfg.tol,
                max_iter=int(cfg.max_iterations),
                output_file=out_file,
                file_print_level=3,
                **{**extra, **cfg.ipopt_overrides},
            )
        elif name == "snopt":
            solver, out_file = SnoptSolver(), os.path.join(tmp, "snopt.out")
            # The planner's tol is SNOPT's optimality tolerance as it is IPOPT's (SNOPT's default 2e-6
            # polished warm starts for 25 more major iterations with the same durations, 2026-12-24).
            options = snopt_options(
                **{
                    "Major iterations limit": int(cfg.max_iterations),
                    "Major optimality tolerance": float(cfg.tol),
                    "Major print level": 1,
                }
            )
            options.SetOption(CommonSolverOption.kPrintFileName, out_file)
        else:
            raise ValueError(f"unknown planner solver '{cfg.solver}' (expected 'auto', 'ipopt' or 'snopt')")
        t0 = time.perf_counter()
        with drake_warnings_silenced():  # a failure is reported once, by the PlanningError below
            result = solve(solver, prog, guess, options)
        solve_time = time.perf_counter() - t0
        iterations = iterations_from(out_file) if out_file else None
    return result, solve_time, iterations
