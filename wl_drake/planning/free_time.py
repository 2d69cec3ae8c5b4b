r"""Free final time (issue 26): the guesses of a free-time half, warm starts, and its resampling at Ts.

A free-time half is the NLP (4) on ``N`` knots (a resolution, :attr:`PlannerOptions.free_knots`) of an
interval ``h`` that is a decision variable (:func:`~wl_drake.planning.half_program.build_half_program`)::

    min  w_T N h + sum ||R u_i||^2 + sum ||d_i||^2,   h_min <= h <= h_max,
    x_{i+1} = x_i + h f(x_i, u_i),   |d_i| <= R_d [a_max, gddot_max] h,   the rest of (4)

one IPOPT solve. Its knots are ``h`` apart; the trackers and plan files want the site's ``Ts``.

Resampling at Ts (:func:`resample`): ``N' = ceil(T / Ts)`` knots of Ts, ``T' = N' Ts >= T`` (or one knot
fewer when T is just past a whole number of them, :data:`ROUND_DOWN`); the inputs
are the solution's, time-stretched by ``sigma = T / T' <= 1`` (``u'(t') = sigma u(sigma t')``: slower,
every rate limit scaled by ``sigma^2``), and the states their Euler rollout at Ts from the start, so
the resampled plan satisfies eq. (3) at Ts to rounding. The rollout misses the goal by the
discretisation's difference (centimetres); Gauss-Newton steps remove it, each the least-squares input
change (a small QP, Clarabel) that moves the linearised end state onto the goal within the input,
input-rate and articulation limits::

    min ||du||^2   s.t.  S du = goal - x'_N',   limits on u + du,
    S = [Phi(N', k+1) B_k]_k,   Phi the product of A_j = I + Ts df/dx,  B_k = Ts df/du

The result is verified as every plan (:func:`~wl_drake.planning.plan.verify_half`, and by the outline
between its knots).

Warm starts (:func:`warm_guess`): a previous half (the last cycle's, the plan in force) resampled to
the program's knots, its start and goal offsets to the new ones blended along it (moved with the truck):
the start's over the first gear, the goal's over the second, the cusp where it was (a leg moves with its
own end). A half that carries its program's own knots (:attr:`~wl_drake.planning.plan.PlanHalf.program_knots`, as
many as the program has) starts from those, with each gear's interval: the program's optimum itself,
where the resampled half is a point the solver had to polish from (12 SNOPT iterations warm against 9
cold on the reduced test site; 0 from the knots).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram
from scipy import sparse

from wl_drake.model import VehicleParams, f_rear_batch, jacobians_rear
from wl_drake.optim import constrained_pairs, outline_rows
from wl_drake.planning.cusps import driving_direction
from wl_drake.planning.half_program import gears_of
from wl_drake.planning.initial_guess import GuessConfig, initial_guess
from wl_drake.planning.outline_check import TOL as OUTLINE_TOL

GUESS_SPEED = 0.6
"""Mean speed of a cold guess as a fraction of v_max (the default site's shortest halves' mean speed)."""

PROJECTION_STEPS = 6
"""Gauss-Newton steps of the resampling at most (two or three reach 1e-12 m on the shipped sites)."""

PROJECTION_TOL = 1e-10
"""End-state error (m, rad) at which the resampling stops."""

ROUND_DOWN = 0.25
"""A free-time half T at most this many Ts beyond a whole number of knots is tried on that number first
(:func:`resample`): the quarry's pile -> truck, 12.44 s, is 62 knots, not 63 (2026-12-24)."""

KEEP_BAND = 0.05
"""Outline rows within this (m) of their floor enter a resampling step as linear rows (:func:`resample`'s
``keep``): the ones a step can take below it."""

TRACK_REGULARISATION = 1e-6
"""Weight of ||du||^2 beside the tracking of the free-time states (m^2 per (m/s)^2): keeps the QP strictly
convex where the states do not decide an input (u_{n-1} moves x_n only)."""


def cold_guess(start, goal, N: int, p: VehicleParams, obstacles, safety_distance: float, cfg: GuessConfig):
    """States (N+1, 4), inputs (N+1, 2) and interval h (s) of the reverse-then-forward guess
    (:func:`~wl_drake.planning.initial_guess.initial_guess`) driven at :data:`GUESS_SPEED` v_max."""
    nominal = 0.2
    x, u, info = initial_guess(start, goal, N, nominal, p, obstacles, safety_distance, cfg)
    duration = info["path_length_m"] / (GUESS_SPEED * p.v_max)
    h = duration / N
    return x, u * (nominal / h), h, info


def warm_guess(half, start, goal, N: int, u_start=None):
    """States (N+1, 4), inputs (N+1, 2) and interval h (s; per gear, first then second, from a half's
    program knots) from a previous half (anything with knot times ``t``, states ``x`` and inputs ``u``,
    and optionally ``program_knots``): its program's N knots as they are, else resampled to N knots over
    its duration; the offsets of its ends to ``start`` and ``goal`` blended in time (a truck moved by
    a few decimetres moves the path with it), ``u_0 = u_start`` (0 when None) and ``u_N = 0``.

    With a cusp at knot time t_c the start's offset fades out by t_c and the goal's fades in from it
    (weights ``max(0, 1 - t / t_c)`` and ``max(0, (t - t_c) / (T - t_c))``): the leg that leaves the moved
    end moves with it, the cusp and the leg at the other end stay. Blended over the whole half instead,
    the quarry's truck -> pile after a 0.5 m +y move took 32 SNOPT major iterations against 17, and
    moved the reversing arc's middle 0.3 m up where the optimum lies 0.3 m below it (docs/planner.md).
    Without a cusp: over the whole half."""
    knots = getattr(half, "program_knots", None)
    own_knots = knots is not None and len(knots[0]) == N + 1
    if own_knots:
        tn, xn, un = (np.array(a, dtype=float) for a in knots)
        tn = tn - tn[0]
        T = float(tn[-1])
    else:
        t, x, u = np.asarray(half.t, float), np.asarray(half.x, float), np.asarray(half.u, float)
        t = t - t[0]
        T = float(t[-1])
        tn = np.linspace(0.0, T, N + 1)
        xn = np.column_stack([np.interp(tn, t, x[:, j]) for j in range(4)])
        un = np.column_stack([np.interp(tn, t, u[:, j]) for j in range(2)])
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    # theta on the start's branch: a wrapped heading 2 pi off would ask for a full turn.
    shift = 2.0 * np.pi * round((start[2] - xn[0, 2]) / (2.0 * np.pi))
    xn[:, 2] += shift
    gears = gears_of(un[:, 0])
    cusp = int(np.flatnonzero(gears[1:] != gears[:-1])[0]) + 1 if gears is not None else N
    t_c = tn[cusp] if 0 < cusp < N else None
    legs = [slice(0, N)] if t_c is None else [slice(0, cusp), slice(cusp, N)]
    w_start = 1.0 - tn / T if t_c is None else np.clip(1.0 - tn / t_c, 0.0, 1.0)
    w_goal = tn / T if t_c is None else np.clip((tn - t_c) / (T - t_c), 0.0, 1.0)
    before = _leg_lengths(xn, legs)
    xn += w_start[:, None] * (start - xn[0]) + w_goal[:, None] * (goal - xn[-1])
    xn[0], xn[-1] = start, goal
    # Each leg at the speeds it had: its knot interval scaled with its length (one interval for the
    # whole half when the previous one had no program knots).
    after = _leg_lengths(xn, legs)
    steps = np.diff(tn)
    if own_knots and t_c is not None:
        h = np.array([steps[g].mean() for g in legs]) * _ratio(after, before)
    else:
        h = float(steps.mean() * _ratio(after.sum(), before.sum()))
    un[0] = 0.0 if u_start is None else np.asarray(u_start, float)
    un[-1] = 0.0
    return xn, un, h


def _leg_lengths(x: np.ndarray, legs: list[slice]) -> np.ndarray:
    """Path length (m) of each leg's steps (``legs``: slices of step indices) of states ``x`` (N+1, 4)."""
    step = np.hypot(*np.diff(x[:, :2], axis=0).T)
    return np.array([step[g].sum() for g in legs])


def _ratio(a, b):
    """a / b, 1 where b is (nearly) 0 (a leg that did not move)."""
    b = np.asarray(b, float)
    return np.where(b > 1e-9, np.asarray(a, float) / np.maximum(b, 1e-9), 1.0)


def rollout(x0, u: np.ndarray, Ts: float, p: VehicleParams) -> np.ndarray:
    """States (len(u), 4) of eq. (3) at Ts from ``x0`` under inputs u[0..n-1] (u[n] acts after the end)."""
    x = np.empty((len(u), 4))
    x[0] = x0
    for k in range(len(u) - 1):
        x[k + 1] = x[k] + Ts * f_rear_batch(x[k][None], u[k][None], p)[0]
    return x


def resample(
    x, u, h, Ts: float, p: VehicleParams, goal, u_start=None, round_down: bool = True, keep=None, spare: bool = False
) -> tuple[np.ndarray, np.ndarray] | None:
    """The free-time solution (knots x, u; ``h`` their interval (s), or their times (N+1,) from 0 when the
    intervals differ) as knots of Ts (module docstring): states (N'+1, 4) and inputs (N'+1, 2),
    Euler-consistent at Ts, from x[0] to ``goal`` within ``p``'s limits, ``u_0 = u_start`` (0 when None),
    ``u_N' = 0``; None when the Gauss-Newton steps do not reach the goal.

    ``N' = ceil(T / Ts)``, or (``round_down``) one knot fewer when T is at most :data:`ROUND_DOWN` Ts
    beyond it and the steps land it (``sigma`` a little above 1: the QP's bounds bring the speeds and rates the stretch
    took past their limits back onto them, and the time is made up where they are not at a limit).

    ``keep``: a callable of interior states (k, 4) giving outline rows (k, R), their state gradients
    (k, R, 4) and their floor (m); the steps then keep the rows within :data:`KEEP_BAND` of it above it,
    linearised, and go on past the goal until they do (a step whose QP cannot is taken without them): a
    resampled half that came inside the distance was solved again with a larger margin (the quarry's pile
    -> truck warm after a +y truck move, 2.8 cm short, two solves).

    ``spare``: on ``N' + 1`` knots too when those fail, a slower last resort (the default site's truck ->
    pile under a speed margin of 0.2: its time-optimal solution at the reduced limits left the steps no
    room to land the last 6 mm on 63 knots, and landed on 64, 2026-12-24)."""
    x, u = np.asarray(x, float), np.asarray(u, float)
    h = np.asarray(h, float)
    t_free = np.arange(len(x)) * float(h) if h.ndim == 0 else h
    T = float(t_free[-1])
    n = max(2, math.ceil(T / Ts - 1e-9))
    counts = [n - 1, n] if round_down and n > 2 and T / Ts - (n - 1) <= ROUND_DOWN else [n]
    counts += [n + 1] if spare else []
    for count in counts:
        out = _onto_knots(x, u, t_free, count, Ts, p, np.asarray(goal, float), u_start, keep, count < n)
        if out is not None:
            return out
    return None


def _onto_knots(x, u, t_free, n: int, Ts: float, p: VehicleParams, goal, u_start, keep=None, more=False):
    """:func:`resample` onto n knots of Ts; None when the Gauss-Newton steps do not reach the goal.

    ``more``: the round-down count, ``ceil(T / Ts)`` follows. Then a step whose QP cannot keep the rows,
    taken from states with a row below the verifier's distance (``floor`` less
    :data:`RESAMPLE_KEEP_MARGIN` and its tolerance), gives this count up at once: on the quarry's truck
    -> pile warm after a -y truck move the round-down's five steps more were 0.2 s of a 0.4 s plan, and
    the verifier refused their half. (A later step could keep the rows again; in the halves and shifts
    compared none did, docs/planner.md.)"""
    sigma = float(t_free[-1]) / (n * Ts)
    tq = sigma * Ts * np.arange(n + 1)
    us = sigma * np.column_stack([np.interp(tq, t_free, u[:, j]) for j in range(2)])
    us[0] = 0.0 if u_start is None else np.asarray(u_start, float)
    us[-1] = 0.0
    x_ref = np.column_stack([np.interp(tq, t_free, x[:, j]) for j in range(4)])
    xs = rollout(x[0], us, Ts, p)
    stepped = False
    for _ in range(PROJECTION_STEPS):
        error = goal - xs[-1]
        # The rows of knots 2..n-1 (knot 1 is fixed by u_0), evaluated once for the check and the step.
        kept = keep(xs[2:n]) if keep is not None and n > 2 else None
        inside = kept is not None and bool(np.any(kept[0] < kept[2] - 1e-3))  # 1 mm of rounding allowed
        if np.abs(error).max() <= PROJECTION_TOL and (stepped or sigma <= 1.0) and not inside:
            break
        du = _projection_step(xs, us, Ts, p, error, x_ref, kept)
        if du is None and kept is not None:
            if more and bool(np.any(kept[0] < kept[2] - RESAMPLE_KEEP_MARGIN - OUTLINE_TOL)):
                return None
            du = _projection_step(xs, us, Ts, p, error, x_ref)
        if du is None:
            return None
        us[1:n] += du
        xs = rollout(x[0], us, Ts, p)
        stepped = True
    if np.abs(goal - xs[-1]).max() > 1e-8:
        return None
    xs[-1] = goal
    return xs, us


def _projection_step(xs, us, Ts: float, p: VehicleParams, error, x_ref, kept=None) -> np.ndarray | None:
    """The change of u_1..u_{n-1} (n-1, 2) that moves the linearised end state by ``error`` within the
    limits, keeping the linearised states nearest ``x_ref`` (module docstring); None when the QP fails.

    Lifted: the state changes dx_2..dx_n are variables beside du, tied by dx_{k+1} = A_k dx_k + B_k du_k
    (dx_1 = 0: u_0 is fixed), so every matrix is banded; the condensed form's dense S^T S made each
    Clarabel solve 25 ms of a resampling's 30 ms (quarry, 70 knots, 2026-12-24)."""
    n = len(us) - 1
    A, B = jacobians_rear(xs[:-1], us[:-1], p)
    A = np.eye(4) + Ts * A
    B = Ts * B
    m = 2 * (n - 1)  # du_1..du_{n-1}
    ns = 4 * (n - 1)  # dx_2..dx_n
    prog = MathematicalProgram()
    du = prog.NewContinuousVariables(m, "du")
    dx = prog.NewContinuousVariables(ns, "dx")
    # dx_{k+1} - A_k dx_k - B_k du_k = 0, k = 1..n-1 (row block k-1; dx_k is column block k-2).
    rows, cols, vals = [], [], []
    r4 = np.arange(4)
    for k in range(1, n):
        base = 4 * (k - 1)
        rows += [np.repeat(base + r4, 2), base + r4]
        cols += [np.tile(2 * (k - 1) + np.arange(2), 4), m + base + r4]
        vals += [-B[k].ravel(), np.ones(4)]
        if k >= 2:
            rows.append(np.repeat(base + r4, 4))
            cols.append(np.tile(m + 4 * (k - 2) + r4, 4))
            vals.append(-A[k].ravel())
    dyn = sparse.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(ns, m + ns))
    prog.AddLinearEqualityConstraint(dyn, np.zeros(ns), np.concatenate([du, dx]))
    prog.AddLinearEqualityConstraint(np.eye(4), np.asarray(error, float), dx[-4:])
    # Track the free-time solution: positions (m) and angles scaled by the wheelbase (rad -> m).
    w = np.array([1.0, 1.0, p.L_r + p.L_f, p.L_r + p.L_f])
    q = np.tile(w**2, n - 2)
    r = (x_ref[2:n] - xs[2:n]).ravel()
    prog.AddQuadraticCost(np.diag(2.0 * q), -2.0 * q * r, dx[:-4], is_convex=True)
    prog.AddQuadraticCost(2.0 * TRACK_REGULARISATION * np.eye(m), np.zeros(m), du, is_convex=True)
    # Each knot's speed within its gear (a knot at rest: the next moving knot's, as the verifier counts
    # cusps): a step that took a speed near the cusp across zero would add a cusp (the quarry's truck
    # moved 0.5 m in +y, 2026-12-24: "2 cusps" from a solution with one).
    gear = driving_direction(us[:, 0])[1:n]
    lo = np.column_stack([np.where(gear > 0, 0.0, -p.v_max), np.full(n - 1, -p.gdot_max)]).ravel()
    hi = np.column_stack([np.where(gear < 0, 0.0, p.v_max), np.full(n - 1, p.gdot_max)]).ravel()
    cur = us[1:n].ravel()
    prog.AddBoundingBoxConstraint(lo - cur, hi - cur, du)
    # Rates |u_k - u_{k-1}| <= rate Ts for k = 1..n, u_0 and u_n fixed.
    e = np.arange(m)
    D = sparse.csc_matrix(
        (np.concatenate([np.ones(m), -np.ones(m)]), (np.concatenate([e, e + 2]), np.concatenate([e, e]))),
        shape=(2 * n, m),
    )
    rate = np.tile(p.input_rate_max * Ts, n)
    diff = np.diff(us, axis=0).ravel()
    prog.AddLinearConstraint(D, -rate - diff, rate - diff, du)
    # Articulation gamma_k, k = 2..n (gamma_1 is fixed by u_0).
    prog.AddBoundingBoxConstraint(-p.gamma_max - xs[2:, 3], p.gamma_max - xs[2:, 3], dx[3::4])
    if kept is not None:
        # Outline rows of knots 2..n-1 (``keep``'s values, gradients, floor) near their floor, linearised:
        # value + g dx_k >= floor.
        values, grads, floor = kept
        kk, rr = np.nonzero(values < floor + KEEP_BAND)
        if len(kk):
            rows_of = np.repeat(np.arange(len(kk)), 4)
            cols_of = (4 * kk[:, None] + np.arange(4)).ravel()
            G = sparse.csc_matrix((grads[kk, rr].ravel(), (rows_of, cols_of)), shape=(len(kk), ns))
            prog.AddLinearConstraint(G, floor - values[kk, rr], np.full(len(kk), np.inf), dx)
    result = ClarabelSolver().Solve(prog)
    if not result.is_success():
        return None
    return result.GetSolution(du).reshape(n - 1, 2)


RESAMPLE_KEEP_MARGIN = 0.005
"""The resampling keeps the outline rows this far (m) beyond the distance at the knots (between them the
verifier's check may find them nearer)."""


def outline_keep(p: VehicleParams, obstacles, floor: float):
    """The resampling's ``keep`` (:func:`~wl_drake.planning.free_time.resample`): every outline row of
    states (k, 4), their gradients, ``floor`` (m)."""
    pairs = constrained_pairs(obstacles)

    def keep(xs):
        values, grads = outline_rows(xs, p, obstacles, pairs)
        return values.reshape(len(xs), -1), grads.reshape(len(xs), -1, 4), floor

    return keep if obstacles else None
