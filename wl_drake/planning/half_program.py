r"""The program of one half of the loading cycle: the NLP (4) of the offline planner (paper Sec. 2.2,
eq. 4, Table 1) in Drake's ``MathematicalProgram``, and the planner's options.

Each half (pile -> truck, truck -> pile) is one nonlinear program, solved by
:mod:`wl_drake.planning.planner` with IPOPT (SNOPT selectable)::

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

A replan of the rest of a half builds the same program from a moving machine (``u_start``,
:mod:`wl_drake.planning.rest_program`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.solvers import MathematicalProgram

from wl_drake.model import Rectangle, VehicleParams, checks
from wl_drake.optim import MAX_ITERATIONS, EulerDefects, FreeEulerDefects
from wl_drake.planning.half_clearance import add_clearance_rows
from wl_drake.planning.initial_guess import GuessConfig
from wl_drake.planning.search import SearchSettings

DEFAULT_COLLISION_MODEL = "outline"
"""The planner's collision model by default: the machine's frames (issue 25). 'points' is the paper's
setting (eq. 4), for the shipped ``paper`` site, whose unloading pose the outline cannot leave at 0.5 m
(the rear frame has no way past the pile's corner: docs/planner.md)."""


@dataclass
class PlannerOptions:
    """Weights, solver choice and solver options of the planner (Table 1 defaults)."""

    R: tuple[float, float] = (1.0, 1.0)
    """Input weight diag (s/m, s/rad): cost ||R u||^2."""
    R_d: tuple[float, float] = (8.0, 24.0)
    """Input-rate weight diag, 8 diag(1, 3): cost ||R_d (u_i - u_{i-1})||^2."""
    solver: str = "auto"
    """'auto' (default): IPOPT for fixed halves (the paper's planner), SNOPT for free-time halves (its SQP
    with a quasi-Newton Hessian solves them in 14-30 major iterations where IPOPT's L-BFGS takes 100-250:
    docs/planner.md); or 'ipopt' or 'snopt' for both."""
    max_iterations: int = 3000
    """Iteration limit of the solver (makes hostile sites end deterministically)."""
    tol: float = 1e-4
    """The solver's convergence tolerance: IPOPT's ``tol``, SNOPT's major optimality tolerance (its
    feasibility tolerance stays SNOPT's own, 1e-6: the verifier's defects)."""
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
    speed_margin: float = 0.0
    """Fraction (-) of ``v_max`` and ``a_max`` held back when planning, in [0, 0.5]; the trackers keep the
    machine's, so the margin is speed authority left for feedback (``wl-drake plan --speed-margin``). 0 is
    the paper's planner. A shift's halves are planned under ``ShiftSettings.speed_margin`` instead (the two
    multiply)."""
    collision_model: str = DEFAULT_COLLISION_MODEL
    """'outline': the frames (and the bucket, for obstacles it may not enter) kept the site's
    ``outline_safety_distance`` from every obstacle by their vertices (:mod:`wl_drake.optim.outline_rows`);
    'points': the paper's eq. 4, rear axle, joint and front axle kept the site's ``safety_distance``."""
    timing: str = "fixed"
    """'fixed': N knots of the site's Ts (the paper's 20 s halves); 'free': :attr:`free_knots` knots
    of an interval h that is a decision variable, cost + ``time_weight`` N h, the result resampled
    at the site's Ts (:mod:`wl_drake.planning.free_time`)."""
    free_knots: int = 60
    """Knots of a free-time half: a resolution, not a duration (h = T / N)."""
    knot_interval_bounds: tuple[float, float] = (0.02, 0.5)
    """Bounds [h_min, h_max] (s) of a free-time half's knot interval."""
    time_weight: float = 300.0
    """w_T (cost per second of the half) of a free-time half."""
    outline_pair_radius: float = 2.5
    """Distance (m) from the guess beyond which an outline row is left out at a knot: a row (a part's corner
    from an obstacle, an obstacle's corner from a part) whose value in the guess exceeds it at the knot and
    both its neighbours (the solver moves the parts by less; a solution that comes nearer than the
    distance to a left-out pair is solved again with every row). ``inf``: every row at every knot. Row by
    row rather than pair by pair over a ten-knot chunk since 2026-12-24: the far corners of a long frame
    are most of a near pair's rows (the quarry's cold solves 0.50 / 0.84 s against 0.89 / 1.60 s in one run)."""
    warm_pair_radius: float = 1.5
    """:attr:`outline_pair_radius` (m) of a warm start (the last cycle's half moved with the truck, a
    retry from a try's solution): its guess is near the optimum, so rows nearer still suffice; fewer rows
    change the QP's working set less (the quarry's truck -> pile after a 0.5 m truck move: 32 SNOPT major
    iterations against 72 at 2.5 m, the same 13.0 s; 1.0 m alike, 0.6-0.75 m solved again with every row,
    2026-12-24). The cold solves keep 2.5 m (1.0-1.5 m took as many iterations or more from the search's path)."""
    fix_gears: bool = True
    """A free-time half keeps the driving direction of its guess at each knot (:func:`gears_of`): the
    cusp's knot fixed, its place and time free, as the peers' planners fix the gears of their
    Hybrid A* guess. False: the speed's sign is free (a second cusp is refused by the verifier)."""
    first_guess: str = "search"
    """A free-time half's cold first guess: 'search', the search over the loader's motion
    (:mod:`wl_drake.planning.search`; the local guess where it finds no path), 'search_only' (no path:
    the half fails there, as a return to the pile does), or 'local', the reverse-then-forward curve
    (:mod:`wl_drake.planning.initial_guess`). Fixed halves use the local one."""
    search: SearchSettings = field(default_factory=SearchSettings)
    """Settings of the search of ``first_guess = 'search'``."""
    second_search: SearchSettings | None = field(default_factory=lambda: SearchSettings(join_distance=0.75))
    """Settings of a second search whose path a free-time half is solved from when the solve from the
    first search's fails (None: no second try). Trees that join within 1.5 m (the first's) put the
    quarry's cusps where the shortest halves have them (12.4 s halves against 13.6-13.8 s at 0.75 m); at
    0.75 m the quarry's truck turned by +0.5 rad plans, where 1.5 m fails (2026-12-24)."""
    resample_margin: float = 0.02
    """Distance (m) a free-time half's program keeps beyond the safety distance: resampling at Ts moves
    the knots by up to a few centimetres, and the resampled plan is verified against the distance itself."""

    def solver_name(self) -> str:
        """The NLP solver of a half: :attr:`solver`, with 'auto' resolved by :attr:`timing`."""
        if self.solver == "auto":
            return "snopt" if self.timing == "free" else "ipopt"
        return self.solver

    def validate_for(self, scenario) -> None:
        """:meth:`validate` against a scenario's vehicle and its two poses."""
        self.validate(
            scenario.vehicle, {"loading_pose": scenario.loading_pose, "unloading_pose": scenario.unloading_pose}
        )

    def validate(self, p: VehicleParams, poses: dict | None = None) -> None:
        """Raise ValueError naming the offending option; ``poses``: name -> fixed pose of a half."""
        checks.one_of(self, "solver", ("auto", "ipopt", "snopt"))
        checks.integer_in(self, "max_iterations", 1, MAX_ITERATIONS)
        checks.integer_in(self, "knots_per_binding", 1, MAX_ITERATIONS)
        checks.positive(self, "tol")
        checks.one_of(self, "collision_model", ("outline", "points"))
        checks.one_of(self, "timing", ("fixed", "free"))
        checks.one_of(self, "first_guess", ("search", "search_only", "local"))
        self.search.validate()
        if self.second_search is not None:
            self.second_search.validate()
        checks.integer_in(self, "free_knots", 4, MAX_ITERATIONS)
        checks.positive(self, "time_weight")
        checks.nonnegative(self, "resample_margin")
        for name in ("outline_pair_radius", "warm_pair_radius"):
            if not (getattr(self, name) > 0.0):
                raise ValueError(f"{name}: must be > 0 m (inf: every pair), got {getattr(self, name)!r}")
        lo, hi = self.knot_interval_bounds
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(f"knot_interval_bounds: must be 0 < h_min < h_max (s), got {self.knot_interval_bounds!r}")
        checks.in_range(self, "speed_margin", 0.0, 0.5)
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


def gears_of(v: np.ndarray, eps: float = 1e-6) -> np.ndarray | None:
    """Driving directions (N+1,) of a guess's speeds ``v`` (N+1,) (m/s) with exactly one cusp: the first
    direction up to the knot where the speed changes sign, the other from there (the knot at the cusp
    itself in the second); None when the guess does not change direction exactly once."""
    v = np.asarray(v, float)
    moving = np.flatnonzero(np.abs(v) > eps)
    if len(moving) < 2:
        return None
    signs = np.sign(v[moving])
    flips = np.flatnonzero(signs[1:] != signs[:-1])
    if len(flips) != 1:
        return None
    cusp = int(moving[flips[0] + 1])
    gears = np.full(len(v), signs[0])
    gears[cusp:] = -signs[0]
    return gears


@dataclass
class HalfProblem:
    """The NLP of one half, built once; :meth:`solve` runs it from a guess."""

    prog: MathematicalProgram
    X: np.ndarray
    U: np.ndarray
    D: np.ndarray
    H: np.ndarray | None = None
    """The knot intervals (decision variables) of a free-time half: one, or the reverse's and the forward's
    when the gears are fixed; None for a fixed Ts."""
    pruned: bool = False
    """Whether some outline rows far from the guess were left out (:attr:`PlannerOptions.outline_pair_radius`)."""
    segment: np.ndarray | None = None
    """(N,) the index in :attr:`H` of each step's interval (step i from knot i to i + 1)."""

    def step_times(self, h) -> np.ndarray:
        """Knot times (N+1,) (s) from 0 of a free-time half with interval values ``h`` (len(H),)."""
        return np.concatenate([[0.0], np.cumsum(np.asarray(h, float)[self.segment])])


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
    near: np.ndarray | None = None,
    gears: np.ndarray | None = None,
    min_duration_s: float = 0.0,
) -> HalfProblem:
    """The NLP (4) of one half, N steps of Ts (s) from ``start`` to ``goal`` (rear-axle states).

    ``safety_distance``: the distance (m) of ``cfg.collision_model`` (the site's ``safety_distance`` for
    the points, its ``outline_safety_distance`` for the outline). With ``cfg.timing == 'free'`` the
    step is the variable :attr:`HalfProblem.H` in ``cfg.knot_interval_bounds`` (``Ts``: unused), the
    rate limits are ``|d_i| <= R_d [a_max, gddot_max] h`` and the cost gains ``time_weight N h``.
    ``u_start``: the fixed first input u_0 = [v (m/s), gdot (rad/s)]; None (default) is at rest,
    the offline planner's u_0 = 0. A replan from a moving machine fixes it to the command in force
    (:func:`wl_drake.planning.replan_rest`). ``clearance_floor``: the clearance of each knot 0..N
    (m) in place of ``safety_distance`` (:func:`~wl_drake.planning.plan.regain_floor`). ``near``: the
    guess's states (N+1, 4); with the outline, a row is kept only at the knots where the guess brings it
    within ``cfg.outline_pair_radius`` (:func:`~wl_drake.planning.half_clearance.add_clearance_rows`;
    :attr:`HalfProblem.pruned` says whether any was left out). ``gears``:
    each knot's driving direction (N+1,), -1 reverse (v <= 0), +1 forward (v >= 0), 0 either: the cusp's
    knot fixed where the guess has it, its place and time free (:func:`gears_of`). ``min_duration_s``: a
    free-time half lasts at least this, ``sum_i h_i >= T_min`` (s; the boom's lift time of issue 29); a
    fixed half lasts N Ts, which its caller chooses.
    """
    prog = MathematicalProgram()
    X = prog.NewContinuousVariables(N + 1, 4, "x")
    U = prog.NewContinuousVariables(N + 1, 2, "u")
    D = prog.NewContinuousVariables(N, 2, "d")
    free = cfg.timing == "free"
    # A free half's knot interval: one, or one per gear when the gears are fixed (the cusp's knot is
    # then fixed, but the reverse and the forward part each last as long as they need).
    segment = np.zeros(N, int)  # step i (knot i to i+1) -> its interval
    flips = np.flatnonzero(np.asarray(gears)[1:] != np.asarray(gears)[:-1]) if gears is not None else []
    if free and len(flips):  # one gear throughout (a forward return): one interval
        segment[int(flips[0]) + 1 :] = 1
    H = prog.NewContinuousVariables(int(segment.max()) + 1, "h") if free else None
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
        Q = 2.0 * (np.diag(np.tile(R**2, N + 1)) + Dm.T @ W @ Dm)
        prog.AddQuadraticCost(Q, np.zeros(n), U.ravel(), is_convex=True)
        Aeq = np.hstack([np.eye(2), -np.diag(Rd), np.diag(Rd)])
        for i in range(1, N + 1):
            prog.AddLinearEqualityConstraint(Aeq, np.zeros(2), np.concatenate([D[i - 1], U[i], U[i - 1]]))

    # Bounds (one binding each so IPOPT sees plain variable bounds).
    big = np.inf
    v_lo, v_hi = np.full(N + 1, -p.v_max), np.full(N + 1, p.v_max)
    if gears is not None:
        v_lo[np.asarray(gears) > 0] = 0.0
        v_hi[np.asarray(gears) < 0] = 0.0
    w_max = np.full(N + 1, p.gdot_max)
    prog.AddBoundingBoxConstraint(
        np.column_stack([v_lo, -w_max]).ravel(), np.column_stack([v_hi, w_max]).ravel(), U.ravel()
    )
    prog.AddBoundingBoxConstraint(
        np.tile([-big, -big, -big, -p.gamma_max], N + 1), np.tile([big, big, big, p.gamma_max], N + 1), X.ravel()
    )
    if free:
        nh = len(H)
        prog.AddBoundingBoxConstraint(
            np.full(nh, cfg.knot_interval_bounds[0]), np.full(nh, cfg.knot_interval_bounds[1]), H
        )
        steps = np.bincount(segment, minlength=nh).astype(float)
        prog.AddLinearCost(cfg.time_weight * steps, 0.0, H)
        if min_duration_s > 0.0:
            prog.AddLinearConstraint(steps[None, :], [float(min_duration_s)], [np.inf], H)
    if cfg.enforce_rate_limits and free:
        # |d_i| <= R_d rate h: two linear rows per input and knot, d_i -+ R_d rate h <= 0, with h the
        # interval between u_{i-1} and u_i (step i-1's).
        slope = Rd * p.input_rate_max
        A = np.zeros((4 * N, 2 * N + nh))
        for i in range(N):
            A[4 * i : 4 * i + 2, 2 * i : 2 * i + 2] = np.eye(2)
            A[4 * i + 2 : 4 * i + 4, 2 * i : 2 * i + 2] = -np.eye(2)
            A[4 * i : 4 * i + 4, 2 * N + segment[i]] = -np.tile(slope, 2)
        prog.AddLinearConstraint(A, np.full(4 * N, -np.inf), np.zeros(4 * N), np.append(D.ravel(), H))
    elif cfg.enforce_rate_limits:
        dmax = Rd * p.input_rate_max * Ts
        prog.AddBoundingBoxConstraint(np.tile(-dmax, N), np.tile(dmax, N), D.ravel())
    prog.AddBoundingBoxConstraint(np.asarray(start, float), np.asarray(start, float), X[0])
    prog.AddBoundingBoxConstraint(np.asarray(goal, float), np.asarray(goal, float), X[N])
    u0 = np.zeros(2) if u_start is None else np.asarray(u_start, float)
    prog.AddBoundingBoxConstraint(u0, u0, U[0])
    prog.AddBoundingBoxConstraint(np.zeros(2), np.zeros(2), U[N])

    # Dynamics in chunks of k knots.
    k = max(1, cfg.knots_per_binding)
    # Each chunk within one interval's steps.
    starts = [i0 for a, b in _runs(segment) for i0 in range(a, b, k)]
    ends = [min(i0 + k, b) for a, b in _runs(segment) for i0 in range(a, b, k)]
    for i0, i1 in zip(starts, ends):
        kk = i1 - i0
        chunk = FreeEulerDefects(kk, p) if free else EulerDefects(kk, Ts, p)
        h_var = [H[segment[i0]]] if free else []
        vars_ = np.concatenate([X[i0 : i0 + kk + 1].ravel(), U[i0 : i0 + kk].ravel(), h_var])
        b = prog.AddConstraint(
            chunk, np.zeros(4 * kk), np.zeros(4 * kk), vars_, description=f"dynamics[{i0}:{i0 + kk}]"
        )
        if cfg.declare_sparsity:
            b.evaluator().SetGradientSparsityPattern(chunk.sparsity)

    # Obstacles at the interior knots (the endpoints are fixed and validated).
    pruned = add_clearance_rows(
        prog, X, p, obstacles, safety_distance, cfg, k=k, clearance_floor=clearance_floor, near=near
    )
    return HalfProblem(prog, X, U, D, H, pruned, segment)


def _runs(segment: np.ndarray) -> list[tuple[int, int]]:
    """[(first step, end step)] of each run of equal entries of ``segment``."""
    cuts = [0, *(np.flatnonzero(np.diff(segment)) + 1).tolist(), len(segment)]
    return list(zip(cuts[:-1], cuts[1:]))
