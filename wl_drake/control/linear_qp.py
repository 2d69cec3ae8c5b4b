r"""The tracking QP that LPV-MPC and adaptive LTI-MPC share (paper eq. 10), condensed.

Given the error dynamics ``x_e(i+1) = A_i x_e(i) + B_i u_e(i)`` (LPV: along the plan, eq. 9;
LTI: one pair held over the horizon), the states are eliminated:
``x_e = Phi x_e(0) + Gamma U`` with ``U = [u_e(0); ...; u_e(N-1)]``::

    min_{U, s}  sum_{i=1}^{N-1} x_e(i)' Q'Q x_e(i) + x_e(N)' Q_f'Q_f x_e(N) + sum_i u_e(i)' R'R u_e(i)
                + w2 ||s||^2 + w1 sum(s)
    s.t.  u_min <= u*(i) + u_e(i) <= u_max                         (hard)
          |u(i) - u(i-1)| <= [a_max, gddot_max] Ts, u(-1) = last applied   ('physical' only, hard)
          |gamma*(i) + gamma_e(i)| <= gamma_max + s_i, s_i >= 0, i = 1..N  (soft)
          sd_jm(x*_i) + grad sd_jm(x*_i) . x_e(i) >= margin - c_i, c_i >= 0    (soft; with obstacles)

The clearance rows (with obstacles, issue 13; :mod:`wl_drake.control.clearance_rows`) change their
matrix per step: they are one more linear constraint whose coefficients are replaced per step;
with no row kept by their presolve, the program without them is solved (the same solution).

The cost reads ``||Q x||^2`` as ``x' Q' Q x`` (see :class:`~wl_drake.control.settings.MpcSettings`).
``gamma_e(i) = gamma_e(0) + Ts sum_{j<i} gdot_e(j)`` in both representations, so the
articulation and rate rows are constant matrices: per step only the cost (H, g) and
the bounds change. The program is built once; each step calls ``UpdateCoefficients``
on one quadratic cost and ``set_bounds`` on one linear constraint that holds every
changing row. The condensed form (3N variables, one cost binding) was measured faster
than sparse forms (docs/performance.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from wl_drake.control.clearance_rows import clearance_rows, input_reach
from wl_drake.control.condenser import Condenser
from wl_drake.control.settings import MpcSettings
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import solve as solve_program  # `solve` is also a method of LinearMpcQp


@dataclass
class QpSolution:
    """Result of one QP solve."""

    u_e: np.ndarray
    """Input corrections u_e(0..N-1), shape (N, 2) (NaN when the solve failed)."""
    success: bool
    status: str
    slack_max: float = 0.0
    """Largest articulation slack (rad)."""
    clearance_slack_max: float = 0.0
    """Largest clearance slack (m); 0 when no clearance row was kept."""


@dataclass
class _Program:
    """One built-once QP in U (and, with slacks, the articulation slacks s).

    All rows that change per step sit in one linear constraint ``rows`` (one bound update
    per step): the input box ``[box]``, the rate rows ``[rate]`` and the articulation rows
    ``Gg U - s <= upper`` at ``[gamma_up]`` and ``Gg U + s >= lower`` at ``[gamma_lo]``.
    ``lo`` and ``hi`` are the bound buffers written in place.
    """

    prog: MathematicalProgram
    cost: object
    rows: object
    lo: np.ndarray
    hi: np.ndarray
    box: slice
    rate: slice | None
    gamma_up: slice | None
    gamma_lo: slice | None
    H: np.ndarray
    g: np.ndarray
    clearance: object = None
    """The clearance rows ``C U + c >= lower`` (a linear constraint replaced per step), or None."""
    H_u: np.ndarray = field(init=False)
    """The input block ``H[:2N, :2N]`` (a view), written per step."""
    g_u: np.ndarray = field(init=False)
    """``g[:2N]`` (a view)."""

    def __post_init__(self):
        m = self.box.stop  # 2N: one box row per input
        self.H_u, self.g_u = self.H[:m, :m], self.g[:m]


class LinearMpcQp:
    """The tracking QP with a given sequence (A_i, B_i); built once, solved per step.

    LPV-MPC passes the Jacobians along the plan; adaptive LTI-MPC the same matrix at
    every step of the horizon (:mod:`wl_drake.control.lti`).

    Two programs are built once: one with the soft articulation rows and their N slacks,
    one without. An exact presolve (:meth:`set_bounds`) drops the rows that the hard
    bounds make redundant; when no articulation row is left, the slacks would sit at
    zero, and the smaller program (2N variables instead of 3N) is solved.
    """

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float, obstacles: list[Rectangle] = ()):
        self.settings, self.vehicle, self.Ts = settings, vehicle, Ts
        self.obstacles = list(obstacles) if settings.obstacle_rows else []
        # Drop rows that cannot be active (exact; switched off only to test that).
        self.presolve = True
        # Drake's MathematicalProgramResult of the latest solve (solver details for profiling).
        self.last_result = None
        N = self.N = settings.horizon
        self.rate_limited = settings.formulation == "physical"
        self._w_states = {}  # by state dimension 4 + m
        # Input weight plus the input-rate weight: sum_i ||R_rate (u(i) - u(i-1))||^2 = ||Dm U + du||^2_W,
        # Dm the first difference of the stacked inputs, du the nominal differences (u(-1) the command in force).
        Dm = np.eye(2 * N) - np.eye(2 * N, k=-2)
        self._w_rate = np.tile(settings.rate_weight, N)
        self._DmT_W = Dm.T * self._w_rate
        self._Rbar = np.diag(np.tile(settings.input_weight, N)) + self._DmT_W @ Dm
        self._rated = bool(np.any(self._w_rate))
        self._condensers = {}  # by state dimension 4 + m
        # gamma_e(i) = gamma_e(0) + Ts sum_{j<i} gdot_e(j), i = 1..N
        self._Gg = np.zeros((N, 2 * N))
        for i in range(1, N + 1):
            self._Gg[i - 1, 1 : 2 * i : 2] = Ts
        self.soft = self._build(slack=True)
        self.plain = self._build(slack=False)
        # With the rows on: the soft program plus the clearance slacks and rows, used when a row is kept (a
        # step may bring its own obstacles: the site in force).
        self.with_clearance = self._build(slack=True, clearance=True) if settings.obstacle_rows else None
        self.active = self.soft
        self._rate_step = np.tile(vehicle.input_rate_max * Ts, N)
        self._umax = np.tile(vehicle.input_max, N)
        self._neg_umax = -self._umax
        # Reach of u(i) - u(-1) under the rate bounds: (i + 1) [a_max, gddot_max] Ts.
        self._rate_reach = np.repeat(np.arange(1, N + 1), 2) * self._rate_step
        # Extreme articulation rates gdot(i) - gdot(-1) reachable under the rate bound (rows: up,
        # down); without the rate bound only the box limits them.
        spread = vehicle.gddot_max * Ts * np.arange(1, N + 1) if self.rate_limited else np.full(N, np.inf)
        self._rate_spread = np.vstack([spread, -spread])
        self._cumsum = np.triu(np.ones((N, N)))  # r @ this = running sums of r
        self._du = np.empty(2 * N)
        self._ul = np.empty(2 * N)
        if settings.qp.solver == "clarabel":
            self.solver = ClarabelSolver()
            self.options = SolverOptions()
            self.options.SetOption(
                ClarabelSolver.id(), "iterative_refinement_enable", bool(settings.qp.clarabel_iterative_refinement)
            )
            # Drake passes no row with an infinite bound, so Clarabel's own presolve finds nothing.
            self.options.SetOption(ClarabelSolver.id(), "presolve_enable", False)
        else:
            self.solver = OsqpSolver()
            self.options = SolverOptions()
            for k in ("eps_abs", "eps_rel"):
                self.options.SetOption(OsqpSolver.id(), k, settings.qp.osqp_eps)
            self.options.SetOption(OsqpSolver.id(), "max_iter", 20000)
            self.options.SetOption(OsqpSolver.id(), "polishing", 1)

    @property
    def prog(self) -> MathematicalProgram:
        """The program solved by the latest :meth:`solve_current` (or set up by :meth:`set_bounds`)."""
        return self.active.prog

    @property
    def cost(self):
        return self.active.cost

    def _build(self, slack: bool, clearance: bool = False) -> _Program:
        N, st = self.N, self.settings
        prog = MathematicalProgram()
        U = prog.NewContinuousVariables(2 * N, "u_e")
        ns = N if slack else 0
        nc = N if clearance else 0
        nz = 2 * N + ns + nc
        H, g = np.zeros((nz, nz)), np.zeros(nz)
        blocks = [np.eye(2 * N, nz)]
        box, rate, gamma_up, gamma_lo = slice(0, 2 * N), None, None, None
        if self.rate_limited:
            blocks.append(np.eye(2 * N, nz) - np.eye(2 * N, nz, k=-2))
            rate = slice(2 * N, 4 * N)
        if slack:
            s = prog.NewContinuousVariables(N, "s")
            z = np.concatenate([U, s])
            H[2 * N : 3 * N, 2 * N : 3 * N] = 2.0 * st.gamma_slack_quadratic * np.eye(N)
            g[2 * N : 3 * N] = st.gamma_slack_linear
            prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), s)
            I = np.eye(N)
            pad = np.zeros((N, nc))
            start = sum(len(b) for b in blocks)
            blocks += [np.hstack([self._Gg, -I, pad]), np.hstack([self._Gg, I, pad])]
            gamma_up, gamma_lo = slice(start, start + N), slice(start + N, start + 2 * N)
        else:
            z = U
        rows_clearance = None
        if clearance:
            c = prog.NewContinuousVariables(N, "c")
            z = np.concatenate([z, c])
            H[3 * N :, 3 * N :] = 2.0 * st.obstacle_slack_quadratic * np.eye(N)
            g[3 * N :] = st.obstacle_slack_linear
            prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), c)
            # A placeholder row; set_bounds replaces the coefficients (and the number of rows) per step.
            rows_clearance = prog.AddLinearConstraint(np.zeros((1, nz)), [-np.inf], [np.inf], z)
        cost = prog.AddQuadraticCost(H, g, z, is_convex=True)
        A = np.vstack(blocks)
        lo, hi = np.full(len(A), -np.inf), np.full(len(A), np.inf)
        rows = prog.AddLinearConstraint(A, lo, hi, z)
        return _Program(prog, cost, rows, lo, hi, box, rate, gamma_up, gamma_lo, H, g, rows_clearance)

    def _articulation_rows_kept(self, gamma0: float, gdot_last: float) -> tuple[np.ndarray, np.ndarray]:
        """Which rows gamma(i) <= gamma_max (first) and gamma(i) >= -gamma_max (second) can be
        active, i = 1..N: those that gamma reaches under |gdot| <= gdot_max (and the rate
        bound, |gdot(i) - gdot(-1)| <= (i + 1) gddot_max Ts).

        The extreme rates, stacked as two rows, are clipped and summed in one pass:
        ``gamma_hi(i) = gamma0 + Ts sum_{j<i} min(gdot_max, gdot(-1) + (j + 1) gddot_max Ts)``.
        """
        rates = self._rate_spread + gdot_last
        gdm = self.vehicle.gdot_max
        np.minimum(rates, gdm, out=rates)
        np.maximum(rates, -gdm, out=rates)
        reach = rates @ self._cumsum  # the running sums, as one product
        gmax, Ts = self.vehicle.gamma_max, self.Ts
        return reach[0] > (gmax - gamma0) / Ts, reach[1] < (-gmax - gamma0) / Ts

    def _w_state(self, n: int) -> np.ndarray:
        """The stacked state weights for states of dimension n (zero on the actuator states)."""
        w = self._w_states.get(n)
        if w is None:
            st, N = self.settings, self.N
            w = np.tile(st.state_weight(n - 4), N + 1)
            w[:n] = 0.0  # x_e(0) is given: its cost is a constant
            w[-n:] = st.terminal_weight(n - 4)
            self._w_states[n] = w
        return w

    def solve(
        self,
        x_e0: np.ndarray,
        A: np.ndarray,
        B: np.ndarray,
        u_nom: np.ndarray,
        gamma_nom: np.ndarray,
        u_last: np.ndarray,
        *,
        x_nom: np.ndarray | None = None,
        front: bool = False,
        c: np.ndarray | None = None,
        target: np.ndarray | None = None,
        obstacles: list[Rectangle] | None = None,
    ) -> QpSolution:
        """Solve for the corrections.

        ``A`` (N,n,n), ``B`` (N,n,2): discrete error dynamics (n = 4, or 5 with the speed lag); ``u_nom`` (N,2): u*(k..k+N-1);
        ``gamma_nom`` (N+1,): gamma*(k..k+N); ``u_last``: the input applied over the last
        step (zero at the start of a run: the machine is at rest); ``x_nom`` (N+1, 4): the nominal
        states in the representation of ``x_e0`` (``front``), for the clearance rows (None: none);
        ``c`` (N, n): a known affine term of the dynamics (input offsets, estimated disturbances);
        ``target`` (N, n): the error the cost pulls x_e(1..N) to (offset-free targets; None: zero);
        ``obstacles``: the rectangles of the clearance rows this step (None: those it was built with; with
        ``settings.obstacle_rows`` off there are no rows either way).
        """
        E = self._predictions(x_e0, A, B, c)
        rows = None
        if self.with_clearance is not None and x_nom is not None:
            lo, hi = input_reach(u_nom, u_last, self._umax, self._rate_reach if self.rate_limited else None)
            rows = clearance_rows(
                E,
                x_nom,
                front,
                self.obstacles if obstacles is None else obstacles,
                self.vehicle,
                self.settings.rows_margin(),
                lo,
                hi,
                presolve=self.presolve,
                model=self.settings.obstacle_rows_model,
            )
        self.set_bounds(x_e0, u_nom, gamma_nom, u_last, clearance=rows)
        if target is not None:  # after the clearance rows, which need the predicted error itself
            E[1:, :, 0] -= target
        P = self.active
        self._cost_of(E, out=(P.H_u, P.g_u))  # straight into the program's buffers
        if self._rated:
            P.g_u += 2.0 * (self._DmT_W @ self._du)
        self._push_cost()
        return self.solve_current()

    def condensed_cost(
        self, x_e0, A, B, out: tuple[np.ndarray, np.ndarray] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """H (2N x 2N) and g (2N) of the cost in U: 0.5 U' H U + g' U (+ const).

        With ``E = [Phi x_e(0) | Gamma]`` and ``M = E' W E``: ``H = 2 (M[1:, 1:] + R)``,
        ``g = 2 M[1:, 0]`` (one product gives both). ``out``: arrays to write H and g into.
        """
        return self._cost_of(self._predictions(x_e0, A, B), out)

    def _predictions(self, x_e0, A, B, c=None) -> np.ndarray:
        """``E = [Phi x_e(0) | Gamma]`` (N+1, n, 1 + 2N) of :class:`~wl_drake.control.condenser.Condenser`."""
        n = A.shape[1]
        condenser = self._condensers.get(n)
        if condenser is None:
            condenser = self._condensers[n] = Condenser(self.N, n)
        return condenser(A, B, x_e0, c)

    def _cost_of(self, E: np.ndarray, out=None) -> tuple[np.ndarray, np.ndarray]:
        """H and g of :meth:`condensed_cost` from the predictions ``E``."""
        w = self._w_state(E.shape[1])
        E = E.reshape(-1, 1 + 2 * self.N)
        M = E.T @ (w[:, None] * E)
        if out is None:
            return 2.0 * (M[1:, 1:] + self._Rbar), 2.0 * M[1:, 0]
        H, g = out
        np.add(M[1:, 1:], self._Rbar, out=H)
        H *= 2.0
        np.multiply(M[1:, 0], 2.0, out=g)
        return H, g

    def set_cost(self, H: np.ndarray, g: np.ndarray) -> None:
        """Cost of the program chosen by the latest :meth:`set_bounds` (call that first)."""
        P = self.active
        P.H_u[...] = H
        P.g_u[...] = g
        self._push_cost()

    def _push_cost(self) -> None:
        """Hand the active program's cost buffers to Drake."""
        P = self.active
        P.cost.evaluator().UpdateCoefficients(P.H, P.g, 0.0, is_convex=True)

    def set_bounds(self, x_e0, u_nom, gamma_nom, u_last, clearance=None) -> None:
        """Input box, articulation rows and rate rows, with the exact presolve; chooses the program.

        ``clearance``: the kept clearance rows of :func:`~wl_drake.control.clearance_rows.clearance_rows` (None: none kept); with
        rows, the clearance program is chosen and its rows replaced.

        Presolve: a row that the hard bounds keep from ever being reached cannot be active,
        so its bound is dropped (Drake leaves rows with infinite bounds out of the solver's
        problem). The optimum is unchanged; the solver works on fewer rows:

        * articulation rows: gamma(i) reachable under the articulation-rate box (and the
          rate bound) never reaches +-gamma_max;
        * input box rows (rate-limited formulation): u(i) within u(-1) +- (i + 1) rate Ts
          stays inside the box.
        """
        un = u_nom.reshape(-1)
        u_last = np.asarray(u_last, float)
        P = self.soft
        gmax = self.vehicle.gamma_max
        g0 = x_e0[3]
        if self.presolve:
            keep_up, keep_lo = self._articulation_rows_kept(gamma_nom[0] + g0, u_last[1])
            if not (keep_up.any() or keep_lo.any()):
                P = self.plain
        if clearance is not None:
            P = self.with_clearance
            C, lower = clearance
            P.clearance.evaluator().UpdateCoefficients(C, lower, np.full(len(lower), np.inf))
        self.active = P
        lo, hi = P.lo, P.hi
        box_lo, box_hi = lo[P.box], hi[P.box]
        np.subtract(self._neg_umax, un, out=box_lo)
        np.subtract(self._umax, un, out=box_hi)
        if self.presolve and self.rate_limited:
            ul = self._ul
            ul[0::2], ul[1::2] = u_last[0], u_last[1]
            box_lo[ul - self._rate_reach >= self._neg_umax] = -np.inf
            box_hi[ul + self._rate_reach <= self._umax] = np.inf
        if P.gamma_up is not None:
            upper, lower = hi[P.gamma_up], lo[P.gamma_lo]
            np.subtract(gmax - g0, gamma_nom[1:], out=upper)
            np.subtract(-gmax - g0, gamma_nom[1:], out=lower)
            if self.presolve:
                upper[~keep_up] = np.inf
                lower[~keep_lo] = -np.inf
        du = self._du  # the nominal input differences: the rate rows and the rate cost
        du[2:] = un[2:] - un[:-2]
        du[:2] = un[:2] - u_last
        if P.rate is not None:
            np.subtract(-self._rate_step, du, out=lo[P.rate])
            np.subtract(self._rate_step, du, out=hi[P.rate])
        P.rows.evaluator().set_bounds(lo, hi)

    def solve_current(self) -> QpSolution:
        """Solve the chosen program with its current coefficients and bounds."""
        N = self.N
        result = solve_program(self.solver, self.active.prog, None, self.options)
        self.last_result = result
        ok = result.is_success()
        if not ok:
            return QpSolution(np.full((N, 2), np.nan), False, result.get_solution_result().name)
        sol = result.get_x_val()
        if not math.isfinite(sol.sum()):  # NaN and inf propagate into the sum
            return QpSolution(np.full((N, 2), np.nan), False, "non-finite solution")
        slack, clear = sol[2 * N : 3 * N], sol[3 * N :]
        return QpSolution(
            sol[: 2 * N].reshape(N, 2),
            True,
            "Success",
            float(slack.max()) if len(slack) else 0.0,
            float(clear.max()) if len(clear) else 0.0,
        )
