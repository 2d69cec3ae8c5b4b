r"""LPV-MPC tracking of the planned cycle (paper Sec. 3, eq. 5-10, Table 2).

Error dynamics along the plan (eq. 6-9): with ``x_e = x - x*`` and ``u_e = u - u*``::

    x_e(i+1) = A_i x_e(i) + B_i u_e(i),   A_i = I + Ts df/dx(x*_i, u*_i),  B_i = Ts df/du(x*_i, u*_i)

evaluated at the planned knots k..k+N-1 with the exact Jacobians of our model
(:func:`wl_drake.model.jacobians_rear` / :func:`~wl_drake.model.jacobians_front`), not the
paper's printed ones (which drop the theta-dependence of the front representation).

The QP of eq. (10), condensed: ``x_e = Phi x_e(0) + Gamma U`` with ``U = [u_e(0); ...; u_e(N-1)]``::

    min_{U, s}  sum_{i=1}^{N-1} x_e(i)' Q'Q x_e(i) + x_e(N)' Q_f'Q_f x_e(N) + sum_i u_e(i)' R'R u_e(i)
                + w2 ||s||^2 + w1 sum(s)
    s.t.  u_min <= u*(i) + u_e(i) <= u_max                         (hard)
          |u(i) - u(i-1)| <= [a_max, gddot_max] Ts, u(-1) = last applied   ('physical' only, hard)
          |gamma*(i) + gamma_e(i)| <= gamma_max + s_i, s_i >= 0, i = 1..N  (soft)

The cost reads ``||Q x||^2`` as ``x' Q' Q x`` (see :class:`~wl_drake.mpc_settings.MpcSettings`).
``gamma_e(i) = gamma_e(0) + Ts sum_{j<i} gdot_e(j)`` in both representations, so the
articulation and rate rows are constant matrices: per step only the cost (H, g) and
the bounds change. The program is built once; each step calls ``UpdateCoefficients``
on one quadratic cost and ``set_bounds`` on three constraints.

Condensed vs sparse: the condensed form has 3N variables instead of 9N + 4 and one
cost binding instead of N dynamics bindings; with Drake's per-binding overhead it is
the faster form here (``docs/performance.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from wl_drake.model import VehicleParams, jacobians_front, jacobians_rear
from wl_drake.mpc_settings import MpcSettings
from wl_drake.tracker import ErrorFrame, StepOutcome, TrackerCore, augment, error_frame
from wl_drake.trajectory_source import NominalWindow


@dataclass
class QpSolution:
    """Result of one QP solve."""

    u_e: np.ndarray
    """Input corrections u_e(0..N-1), shape (N, 2) (NaN when the solve failed)."""
    success: bool
    status: str
    slack_max: float = 0.0


def condense(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phi ((N+1) 4 x 4) and Gamma ((N+1) 4 x 2N) of x_e = Phi x_e(0) + Gamma U."""
    N, n, m = B.shape
    Phi = np.zeros((N + 1, n, n))
    Gam = np.zeros((N + 1, n, N * m))
    Phi[0] = np.eye(n)
    for i in range(N):
        Phi[i + 1] = A[i] @ Phi[i]
        Gam[i + 1] = A[i] @ Gam[i]
        Gam[i + 1, :, i * m:(i + 1) * m] = B[i]
    return Phi.reshape((N + 1) * n, n), Gam.reshape((N + 1) * n, N * m)


class LinearMpcQp:
    """The tracking QP with a given sequence (A_i, B_i); built once, solved per step.

    LPV-MPC passes the Jacobians along the plan; adaptive LTI-MPC the same matrix at
    every step of the horizon (:mod:`wl_drake.lti_mpc`).
    """

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float):
        settings.validate()
        self.settings, self.vehicle, self.Ts = settings, vehicle, Ts
        # Drop articulation rows that cannot be active (exact; switched off only to test that).
        self.presolve_gamma = True
        # Drake's MathematicalProgramResult of the latest solve (solver details for profiling).
        self.last_result = None
        N = self.N = settings.horizon
        self.rate_limited = settings.formulation == "physical"
        n = settings.state_dim
        w_state = np.tile(settings.state_weight, N + 1)
        w_state[:n] = 0.0  # x_e(0) is given: its cost is a constant
        w_state[-n:] = settings.terminal_weight
        self._w_state = w_state
        self._Rbar = np.diag(np.tile(settings.input_weight, N))
        prog = self.prog = MathematicalProgram()
        self.U = prog.NewContinuousVariables(2 * N, "u_e")
        self.s = prog.NewContinuousVariables(N, "s")
        z = np.concatenate([self.U, self.s])
        nz = 3 * N
        self._H = np.zeros((nz, nz))
        self._H[2 * N:, 2 * N:] = 2.0 * settings.gamma_slack_quadratic * np.eye(N)
        self._g = np.zeros(nz)
        self._g[2 * N:] = settings.gamma_slack_linear
        self.cost = prog.AddQuadraticCost(self._H, self._g, z, is_convex=True)
        self.input_box = prog.AddBoundingBoxConstraint(np.full(2 * N, -np.inf), np.full(2 * N, np.inf), self.U)
        prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), self.s)
        # gamma_e(i) = gamma_e(0) + Ts sum_{j<i} gdot_e(j), i = 1..N
        Gg = np.zeros((N, 2 * N))
        for i in range(1, N + 1):
            Gg[i - 1, 1:2 * i:2] = Ts
        I = np.eye(N)
        self.gamma_rows = prog.AddLinearConstraint(
            np.block([[Gg, -I], [Gg, I]]), np.full(2 * N, -np.inf), np.full(2 * N, np.inf), z
        )
        if self.rate_limited:
            Dm = np.eye(2 * N) - np.eye(2 * N, k=-2)
            self.rate_rows = prog.AddLinearConstraint(Dm, np.full(2 * N, -np.inf), np.full(2 * N, np.inf), self.U)
        self._rate_step = np.tile(vehicle.input_rate_max * Ts, N)
        self._umax = np.tile(vehicle.input_max, N)
        if settings.solver == "clarabel":
            self.solver = ClarabelSolver()
            self.options = SolverOptions()
            self.options.SetOption(ClarabelSolver.id(), "iterative_refinement_enable",
                                   bool(settings.clarabel_iterative_refinement))
        else:
            self.solver = OsqpSolver()
            self.options = SolverOptions()
            for k in ("eps_abs", "eps_rel"):
                self.options.SetOption(OsqpSolver.id(), k, settings.osqp_eps)
            self.options.SetOption(OsqpSolver.id(), "max_iter", 20000)
            self.options.SetOption(OsqpSolver.id(), "polish", 1)

    def _reachable_gamma(self, gamma0: float, gdot_last: float) -> tuple[np.ndarray, np.ndarray]:
        """Interval of gamma(1..N) reachable under |gdot| <= gdot_max (and the rate bound)."""
        p, N, Ts = self.vehicle, self.N, self.Ts
        if self.rate_limited:
            spread = p.gddot_max * Ts * np.arange(1, N + 1)
            hi = np.minimum(p.gdot_max, gdot_last + spread)
            lo = np.maximum(-p.gdot_max, gdot_last - spread)
        else:
            hi = np.full(N, p.gdot_max)
            lo = -hi
        return gamma0 + Ts * np.cumsum(lo), gamma0 + Ts * np.cumsum(hi)

    def solve(self, x_e0: np.ndarray, A: np.ndarray, B: np.ndarray, u_nom: np.ndarray,
              gamma_nom: np.ndarray, u_last: np.ndarray) -> QpSolution:
        """Solve for the corrections.

        ``A`` (N,n,n), ``B`` (N,n,2): discrete error dynamics (n = 4, or 5 with the speed lag); ``u_nom`` (N,2): u*(k..k+N-1);
        ``gamma_nom`` (N+1,): gamma*(k..k+N); ``u_last``: the input applied over the last
        step (zero at the start of a run: the machine is at rest).
        """
        self.set_cost(*self.condensed_cost(x_e0, A, B))
        self.set_bounds(x_e0, u_nom, gamma_nom, u_last)
        return self.solve_current()

    def condensed_cost(self, x_e0, A, B) -> tuple[np.ndarray, np.ndarray]:
        """H (2N x 2N) and g (2N) of the cost in U: 0.5 U' H U + g' U (+ const)."""
        Phi, Gam = condense(A, B)
        WG = self._w_state[:, None] * Gam
        return 2.0 * (Gam.T @ WG + self._Rbar), 2.0 * (WG.T @ (Phi @ x_e0))

    def set_cost(self, H: np.ndarray, g: np.ndarray) -> None:
        N = self.N
        self._H[:2 * N, :2 * N] = H
        self._g[:2 * N] = g
        self.cost.evaluator().UpdateCoefficients(self._H, self._g, 0.0, is_convex=True)

    def set_bounds(self, x_e0, u_nom, gamma_nom, u_last) -> None:
        """Input box, articulation rows (with the exact presolve) and rate rows."""
        N = self.N
        un = u_nom.ravel()
        self.input_box.evaluator().set_bounds(-self._umax - un, self._umax - un)
        gmax = self.vehicle.gamma_max
        rhs = gamma_nom[1:] + x_e0[3]
        inf = np.full(N, np.inf)
        upper, lower = gmax - rhs, -gmax - rhs
        # Exact presolve: a row that the hard input (and rate) bounds keep from ever reaching
        # |gamma| = gamma_max cannot be active, so its bound is dropped (Drake leaves rows with
        # infinite bounds out of the solver's problem). The optimum is unchanged; the solve is
        # ~40 % faster on steps far from the articulation limit.
        if self.presolve_gamma:
            reach_lo, reach_hi = self._reachable_gamma(gamma_nom[0] + x_e0[3], float(u_last[1]))
            upper = np.where(reach_hi > gmax, upper, np.inf)
            lower = np.where(reach_lo < -gmax, lower, -np.inf)
        self.gamma_rows.evaluator().set_bounds(np.concatenate([-inf, lower]), np.concatenate([upper, inf]))
        if self.rate_limited:
            du = np.empty(2 * N)
            du[2:] = un[2:] - un[:-2]
            du[:2] = un[:2] - np.asarray(u_last, float)
            self.rate_rows.evaluator().set_bounds(-self._rate_step - du, self._rate_step - du)

    def solve_current(self) -> QpSolution:
        """Solve the program with its current coefficients and bounds."""
        N = self.N
        result = self.solver.Solve(self.prog, None, self.options)
        self.last_result = result
        ok = result.is_success()
        if not ok:
            return QpSolution(np.full((N, 2), np.nan), False, result.get_solution_result().name)
        sol = result.get_x_val()
        u_e = sol[:2 * N].reshape(N, 2)
        if not np.all(np.isfinite(u_e)):
            return QpSolution(np.full((N, 2), np.nan), False, "non-finite solution")
        return QpSolution(u_e, True, "Success", float(np.max(sol[2 * N:], initial=0.0)))


class LinearMpc(TrackerCore):
    """A tracker that solves :class:`LinearMpcQp`; subclasses choose the (A_i, B_i)."""

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float):
        super().__init__(settings, vehicle, Ts)
        self.qp = LinearMpcQp(settings, vehicle, Ts)

    def kinematic_jacobians(self, frame: ErrorFrame, u_last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """df/dx (N, 4, 4) and df/du (N, 4, 2) of the kinematic model over the horizon."""
        raise NotImplementedError

    def step(self, window: NominalWindow, x_meas: np.ndarray, u_last: np.ndarray,
             v_meas: float | None = None) -> StepOutcome:
        frame = error_frame(window, x_meas, self.settings, self.vehicle, self.Ts, v_meas)
        dfdx, dfdu = self.kinematic_jacobians(frame, np.asarray(u_last, float))
        A, B = np.eye(4) + self.Ts * dfdx, self.Ts * dfdu
        if frame.alpha > 0.0:
            A, B = augment(A, B, frame.alpha)
        sol = self.qp.solve(frame.x_e0, A, B, frame.u_nom, window.x[:, 3], u_last)
        return StepOutcome(frame.u_nom + sol.u_e, sol.success, sol.status, frame.front)


class LpvMpc(LinearMpc):
    """LPV-MPC: (A_i, B_i) scheduled along the planned knots k..k+N-1 (eq. 9)."""

    name = "lpv"

    def kinematic_jacobians(self, frame: ErrorFrame, u_last: np.ndarray):
        jac = jacobians_front if frame.front else jacobians_rear
        return jac(frame.x_nom[:-1], frame.u_lin, self.vehicle)
