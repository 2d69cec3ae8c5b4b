r"""Offline NL-MPC planner of the Y-shaped loading cycle (paper Sec. 2.2, eq. 4, Table 1).

Each half (pile -> truck, truck -> pile) is one nonlinear program in Drake's
``MathematicalProgram``, solved with IPOPT (SNOPT selectable)::

    min   sum_{i=0..N} ||R u_i||^2 + sum_{i=1..N} ||d_i||^2                  (4)
    s.t.  d_i = R_d (u_i - u_{i-1})                          (lifted input rates)
          x_{i+1} = x_i + Ts f(x_i, u_i),   i = 0..N-1       (eq. 3, Euler)
          x_0 = start, x_N = goal, u_0 = u_N = 0             (at rest at both ends)
          |v_i| <= v_max, |gdot_i| <= gdot_max, |gamma_i| <= gamma_max - margin
          |u_i - u_{i-1}| <= [a_max, gddot_max] Ts           (as bounds on d_i)
          sd_m(p_j(x_i)) >= D   for the rear axle, joint and front axle p_j and
                                every obstacle rectangle m, i = 1..N-1

with R = diag(1, 1), R_d = 8 diag(1, 3) and ``sd`` the exact signed distance to the
rectangle (:mod:`wl_drake.model.geometry`): C1 outside the rectangle, where the constraint is
active since D > 0. The paper writes ``||.||_2``; the squared norm is the usual
smooth reading and the one the reference CasADi costs (99.75 / 100.72) correspond to.
``margin`` is :attr:`PlannerOptions.articulation_margin` (0, the paper's planner, by default):
articulation the trackers keep for feedback, since they are bounded by gamma_max itself.

What makes Drake's IPOPT converge (docs/planner.md has the measurements)
-------------------------------------------------------------------------
* Drake passes IPOPT no Hessian, so IPOPT uses L-BFGS, which cannot follow the plain cost's
  badly conditioned Hessian. Lifting the rates into ``d_i`` with a sparse linear equality
  makes the cost Hessian diagonal (2 I), and L-BFGS starts at that true curvature
  (:data:`wl_drake.optim.TUNED_IPOPT`).
* Dynamics (:class:`wl_drake.optim.EulerDefects`) and obstacle constraints are evaluated by
  vectorised numpy with analytic gradients, several knots per binding, with their gradient
  sparsity declared.
* The plan is re-verified on its own (:func:`wl_drake.planning.verify_half`), so a loose
  ``tol`` costs nothing in the plan's accuracy.

The turning point is not fixed: the initial guess (:mod:`wl_drake.planning.initial_guess`)
reverses first and then drives forward, and the optimiser moves the cusp.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolutionResult

from wl_drake.errors import PlanningError
from wl_drake.model import Rectangle, VehicleParams, checks
from wl_drake.optim import (
    MAX_ITERATIONS,
    ClearanceChunk,
    EulerDefects,
    drake_warnings_silenced,
    ipopt_options,
    snopt_options,
    solve,
    status_text,
)
from wl_drake.planning.initial_guess import GuessConfig, initial_guess
from wl_drake.planning.plan import (
    Plan,
    PlanHalf,
    driving_direction,
    min_footprint_clearance,
    point_clearances,
    regain_floor,
    verify_half,
)

HALF_NAMES = ("pile_to_truck", "truck_to_pile")


@dataclass
class PlannerOptions:
    """Weights, solver choice and solver options of the planner (Table 1 defaults)."""

    R: tuple[float, float] = (1.0, 1.0)
    """Input weight diag (s/m, s/rad): cost ||R u||^2."""
    R_d: tuple[float, float] = (8.0, 24.0)
    """Input-rate weight diag, 8 diag(1, 3): cost ||R_d (u_i - u_{i-1})||^2."""
    solver: str = "ipopt"
    """'ipopt' (default) or 'snopt'."""
    max_iterations: int = 3000
    """Iteration limit of the solver (makes hostile sites end deterministically)."""
    tol: float = 1e-4
    """IPOPT's convergence tolerance."""
    knots_per_binding: int = 10
    """Knots evaluated per Python constraint call."""
    enforce_rate_limits: bool = True
    """Bound |u_i - u_{i-1}| by [a_max, gddot_max] Ts."""
    guess: GuessConfig = field(default_factory=GuessConfig)
    lift_rates: bool = True
    """Lift the input rates into variables d_i (diagonal cost Hessian). False: the plain
    formulation with the banded cost Hessian (kept for the ablation benchmark)."""
    declare_sparsity: bool = True
    """Declare the gradient sparsity of the Python constraints to IPOPT."""
    ipopt_overrides: dict = field(default_factory=dict)
    """IPOPT options that replace or extend the tuned defaults (name -> value)."""
    articulation_margin: float = 0.0
    """Plan with ``|gamma| <= gamma_max - articulation_margin`` (rad); the trackers keep
    ``gamma_max``, so the margin is articulation authority left for feedback. 0 is the
    paper's planner. docs/results.md measures 0.03 rad on the high-fidelity plant."""

    def validate_for(self, scenario) -> None:
        """:meth:`validate` against a scenario's vehicle and its two poses."""
        self.validate(
            scenario.vehicle, {"loading_pose": scenario.loading_pose, "unloading_pose": scenario.unloading_pose}
        )

    def validate(self, p: VehicleParams, poses: dict | None = None) -> None:
        """Raise ValueError naming the offending option; ``poses``: name -> fixed pose of a half."""
        checks.one_of(self, "solver", ("ipopt", "snopt"))
        checks.integer_in(self, "max_iterations", 1, MAX_ITERATIONS)
        checks.integer_in(self, "knots_per_binding", 1, MAX_ITERATIONS)
        checks.positive(self, "tol")
        m = self.articulation_margin
        if not (math.isfinite(m) and 0.0 <= m < p.gamma_max):
            raise ValueError(f"articulation_margin: must be in [0, gamma_max = {p.gamma_max:g}) rad, got {m!r}")
        limit = p.gamma_max - m
        for name, pose in (poses or {}).items():
            if abs(pose[3]) > limit + 1e-12:
                raise ValueError(
                    f"articulation_margin: {m:g} rad plans |gamma| <= {limit:g} rad, "
                    f"but {name} has gamma = {pose[3]:g} rad"
                )


# ---------------------------------------------------------------------------
# The program of one half
# ---------------------------------------------------------------------------


@dataclass
class HalfProblem:
    """The NLP of one half, built once; :meth:`solve` runs it from a guess."""

    prog: MathematicalProgram
    X: np.ndarray
    U: np.ndarray
    D: np.ndarray


def build_half_program(
    start,
    goal,
    N: int,
    Ts: float,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg: PlannerOptions,
    *,
    u_start=None,
    clearance_floor: np.ndarray | None = None,
) -> HalfProblem:
    """The NLP (4) of one half, N steps of Ts (s) from ``start`` to ``goal`` (rear-axle states).

    ``u_start``: the fixed first input u_0 = [v (m/s), gdot (rad/s)]; None (default) is at rest,
    the offline planner's u_0 = 0. A replan from a moving machine fixes it to the command in force
    (:func:`wl_drake.planning.replan_rest`). ``clearance_floor``: the clearance of each knot 0..N
    (m) in place of ``safety_distance`` (:func:`~wl_drake.planning.plan.regain_floor`).
    """
    prog = MathematicalProgram()
    X = prog.NewContinuousVariables(N + 1, 4, "x")
    U = prog.NewContinuousVariables(N + 1, 2, "u")
    D = prog.NewContinuousVariables(N, 2, "d")
    R = np.asarray(cfg.R, float)
    Rd = np.asarray(cfg.R_d, float)

    if cfg.lift_rates:
        # Cost: diagonal quadratic over all u and d (the lifted form, see module docstring).
        z_cost = np.concatenate([U.ravel(), D.ravel()])
        diag = np.concatenate([np.tile(2.0 * R**2, N + 1), np.full(2 * N, 2.0)])
        prog.AddQuadraticCost(np.diag(diag), np.zeros(len(diag)), z_cost, is_convex=True)
        # Lifted rates: d_i - R_d u_i + R_d u_{i-1} = 0, one small linear binding per knot.
        Aeq = np.hstack([np.eye(2), -np.diag(Rd), np.diag(Rd)])
        for i in range(1, N + 1):
            prog.AddLinearEqualityConstraint(Aeq, np.zeros(2), np.concatenate([D[i - 1], U[i], U[i - 1]]))
    else:
        # Plain: sum ||R u_i||^2 + ||R_d (u_i - u_{i-1})||^2 directly on u (banded Hessian);
        # d is then only the rate bound's image, d_i = R_d (u_i - u_{i-1}).
        n = 2 * (N + 1)
        Dm = (np.eye(n) - np.eye(n, k=-2))[2:]
        W = np.diag(np.tile(Rd**2, N))
        H = 2.0 * (np.diag(np.tile(R**2, N + 1)) + Dm.T @ W @ Dm)
        prog.AddQuadraticCost(H, np.zeros(n), U.ravel(), is_convex=True)
        Aeq = np.hstack([np.eye(2), -np.diag(Rd), np.diag(Rd)])
        for i in range(1, N + 1):
            prog.AddLinearEqualityConstraint(Aeq, np.zeros(2), np.concatenate([D[i - 1], U[i], U[i - 1]]))

    # Bounds (one binding each so IPOPT sees plain variable bounds).
    big = np.inf
    prog.AddBoundingBoxConstraint(
        np.tile([-p.v_max, -p.gdot_max], N + 1), np.tile([p.v_max, p.gdot_max], N + 1), U.ravel()
    )
    prog.AddBoundingBoxConstraint(
        np.tile([-big, -big, -big, -p.gamma_max], N + 1), np.tile([big, big, big, p.gamma_max], N + 1), X.ravel()
    )
    if cfg.enforce_rate_limits:
        dmax = Rd * p.input_rate_max * Ts
        prog.AddBoundingBoxConstraint(np.tile(-dmax, N), np.tile(dmax, N), D.ravel())
    prog.AddBoundingBoxConstraint(np.asarray(start, float), np.asarray(start, float), X[0])
    prog.AddBoundingBoxConstraint(np.asarray(goal, float), np.asarray(goal, float), X[N])
    u0 = np.zeros(2) if u_start is None else np.asarray(u_start, float)
    prog.AddBoundingBoxConstraint(u0, u0, U[0])
    prog.AddBoundingBoxConstraint(np.zeros(2), np.zeros(2), U[N])

    # Dynamics in chunks of k knots.
    k = max(1, cfg.knots_per_binding)
    for i0 in range(0, N, k):
        kk = min(k, N - i0)
        chunk = EulerDefects(kk, Ts, p)
        vars_ = np.concatenate([X[i0 : i0 + kk + 1].ravel(), U[i0 : i0 + kk].ravel()])
        b = prog.AddConstraint(
            chunk, np.zeros(4 * kk), np.zeros(4 * kk), vars_, description=f"dynamics[{i0}:{i0 + kk}]"
        )
        if cfg.declare_sparsity:
            b.evaluator().SetGradientSparsityPattern(chunk.sparsity)

    # Obstacles at the interior knots (the endpoints are fixed and validated).
    if obstacles:
        for i0 in range(1, N, k):
            kk = min(k, N - i0)
            chunk = ClearanceChunk(kk, p, obstacles)
            lower = (
                np.full(chunk.nout, safety_distance)
                if clearance_floor is None
                else np.repeat(np.asarray(clearance_floor, float)[i0 : i0 + kk], 3 * len(obstacles))
            )
            b = prog.AddConstraint(
                chunk,
                lower,
                np.full(chunk.nout, np.inf),
                X[i0 : i0 + kk].ravel(),
                description=f"clearance[{i0}:{i0 + kk}]",
            )
            if cfg.declare_sparsity:
                b.evaluator().SetGradientSparsityPattern(chunk.sparsity)
    return HalfProblem(prog, X, U, D)


_ITER_RE = re.compile(r"Number of Iterations\.*:\s*(\d+)")


def _iterations_from(output_file: str) -> int | None:
    try:
        with open(output_file) as f:
            m = _ITER_RE.findall(f.read())
    except OSError:
        return None
    return int(m[-1]) if m else None


def plan_half(
    name: str,
    start,
    goal,
    N: int,
    Ts: float,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg: PlannerOptions | None = None,
    *,
    regain: bool = False,
) -> PlanHalf:
    """Plan one half; raises :class:`PlanningError` when the solver fails.

    ``regain``: a start inside the safety distance (a machine that stopped a few centimetres inside it)
    is planned from, regaining the distance over the first knots (:func:`~wl_drake.planning.plan.regain_floor`);
    False: the start must keep it, as the site's poses do.
    """
    cfg = cfg or PlannerOptions()
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    # The program and its guess see the planning limit; the plan is verified against the machine's.
    p_plan = replace(p, gamma_max=p.gamma_max - cfg.articulation_margin) if cfg.articulation_margin else p
    c0 = float(point_clearances(start[None], p, obstacles).min()) if (regain and obstacles) else math.inf
    if c0 <= 0.0:
        raise PlanningError(f"planning {name}: the start has an axle point inside an obstacle ({c0:.3f} m)")
    start_clearance = c0 if c0 < safety_distance else None
    floor = regain_floor(c0, safety_distance, N) if start_clearance is not None else None
    problem = build_half_program(start, goal, N, Ts, p_plan, obstacles, safety_distance, cfg, clearance_floor=floor)
    x0, u0, guess_info = initial_guess(start, goal, N, Ts, p_plan, obstacles, safety_distance, cfg.guess)
    Rd = np.asarray(cfg.R_d, float)
    guess = np.zeros(problem.prog.num_vars())
    prog = problem.prog
    prog.SetDecisionVariableValueInVector(problem.X, x0, guess)
    prog.SetDecisionVariableValueInVector(problem.U, u0, guess)
    prog.SetDecisionVariableValueInVector(problem.D, (u0[1:] - u0[:-1]) * Rd, guess)

    with tempfile.TemporaryDirectory() as tmp:
        if cfg.solver == "ipopt":
            solver, out_file = IpoptSolver(), os.path.join(tmp, "ipopt.out")
            options = ipopt_options(
                tol=cfg.tol,
                max_iter=int(cfg.max_iterations),
                output_file=out_file,
                file_print_level=3,
                **cfg.ipopt_overrides,
            )
        elif cfg.solver == "snopt":
            solver, out_file = SnoptSolver(), None
            options = snopt_options(**{"Major iterations limit": int(cfg.max_iterations)})
        else:
            raise ValueError(f"unknown planner solver '{cfg.solver}' (expected 'ipopt' or 'snopt')")
        t0 = time.perf_counter()
        with drake_warnings_silenced():  # a failure is reported once, by the PlanningError below
            result = solve(solver, prog, guess, options)
        solve_time = time.perf_counter() - t0
        iterations = _iterations_from(out_file) if out_file else None

    x = result.GetSolution(problem.X)
    u = result.GetSolution(problem.U)
    status = status_text(result)
    half = PlanHalf(
        name=name,
        t=np.arange(N + 1) * Ts,
        x=x,
        u=u,
        direction=driving_direction(u[:, 0]),
        solver=result.get_solver_id().name(),
        status=status,
        solve_time_s=solve_time,
        iterations=iterations,
        cost=float(result.get_optimal_cost()) if np.isfinite(result.get_optimal_cost()) else float("nan"),
        min_clearance_m=float(point_clearances(x, p, obstacles).min()) if obstacles else float("inf"),
        min_footprint_clearance_m=min_footprint_clearance(x, p, obstacles),
    )
    check = verify_half(half, start, goal, p, obstacles, safety_distance, start_clearance=start_clearance)
    problems = check.violations()
    acceptable = result.is_success()  # Drake's SolutionResult: IPOPT's acceptable point counts as found
    if not (acceptable and not problems):
        worst = problems[0] if problems else "none of the checked constraints (the solver still failed)"
        # A solver failure gets a hint at what to change; a solved plan that fails a check
        # (a second cusp, say) is described by that check alone.
        if acceptable:
            hint = ""
        elif result.get_solution_result() == SolutionResult.kIterationLimit:
            hint = (
                f"; the solver stopped at its iteration limit ({cfg.max_iterations}): raise it "
                f"(`wl-drake plan --max-iterations`, default {PlannerOptions().max_iterations})"
            )
        else:
            hint = _failure_hint(start, goal, guess_info["path_length_m"], N * Ts, p)
        if cfg.articulation_margin > 0:
            hint += (
                f"; the articulation margin ({cfg.articulation_margin:g} rad) widens every turn, so a smaller "
                f"one may plan this site"
            )
        raise PlanningError(
            f"planning {name} failed: solver {half.solver} status '{status}' after "
            f"{iterations if iterations is not None else '?'} iterations; most violated: {worst}{hint}"
        )
    return half


def _failure_hint(start, goal, guess_length_m: float, duration_s: float, p: VehicleParams) -> str:
    """What to change when a half is not found: the time (N Ts) or the geometry.

    The straight line between the poses bounds the path from below; the reverse-then-forward
    guess estimates it (in a cramped site the guess loops wide, so its length alone would
    blame the time for what the geometry does).
    """
    geometry = (
        f"the poses and obstacles may leave no room for a reverse-then-forward path at the "
        f"minimum turning radius {p.min_turning_radius():.2f} m: move the poses apart or the obstacles away"
    )
    straight = float(np.hypot(*(np.asarray(goal[:2]) - np.asarray(start[:2]))))
    if straight / duration_s > 0.5 * p.v_max:
        return (
            f"; N Ts = {duration_s:g} s is too short: even the straight line ({straight:.1f} m) needs a mean "
            f"speed of {straight / duration_s:.2f} m/s: raise planner.N or planner.Ts"
        )
    if guess_length_m / duration_s > 0.5 * p.v_max:
        return (
            f"; the site may be too large for N Ts = {duration_s:g} s (the initial guess, ~{guess_length_m:.1f} m, "
            f"needs a mean speed of {guess_length_m / duration_s:.2f} m/s): raise planner.N or planner.Ts; "
            f"if that does not help, {geometry}"
        )
    return f"; the time is not short, so {geometry}"


def plan_cycle(scenario, cfg: PlannerOptions | None = None, *, progress=None) -> Plan:
    """Plan both halves of the loading cycle of ``scenario``.

    ``progress``: optional callable taking a one-line status string.
    """
    cfg = cfg or PlannerOptions()
    p = scenario.vehicle
    cfg.validate_for(scenario)
    rects = scenario.rectangles()
    N, Ts = scenario.planner.N, scenario.planner.Ts
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    halves = []
    for name, (a, b) in zip(HALF_NAMES, ends):
        if progress:
            progress(f"planning {name} (N = {N}, Ts = {Ts:g} s) with {cfg.solver.upper()} ...")
        half = plan_half(name, a, b, N, Ts, p, rects, scenario.safety_distance, cfg)
        if progress:
            progress(
                f"  {half.status}: {half.iterations} iterations, {half.solve_time_s:.2f} s, cost {half.cost:.2f}, "
                f"min clearance {half.min_clearance_m:.3f} m"
            )
        halves.append(half)
    return Plan(
        scenario=scenario.name,
        scenario_sha256=scenario.sha256(),
        Ts=Ts,
        N=N,
        vehicle=asdict(p),
        halves=halves,
        articulation_margin=float(cfg.articulation_margin),
    )
