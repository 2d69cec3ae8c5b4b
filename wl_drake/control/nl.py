r"""Nonlinear MPC tracker, the paper's other baseline (Sec. 4).

The same cost and constraints as LPV-MPC (:mod:`wl_drake.control.linear_qp`) on the full nonlinear
Euler model of the chosen representation instead of its linearisation::

    min  sum_{i=1}^{N-1} ||Q (x_i - x*_i)||^2 + ||Q_f (x_N - x*_N)||^2 + sum_{i<N} ||R (u_i - u*_i)||^2
         + w2 ||s||^2 + w1 sum(s)
    s.t. x_{i+1} = x_i + Ts f(x_i, u_i),  x_0 = measured state        (eq. 3; see _Defects)
         |u_i| <= u_max;  |u_i - u_{i-1}| <= [a_max, gddot_max] Ts ('physical')
         |gamma_i| <= gamma_max + s_i, s_i >= 0

solved through ``MathematicalProgram`` with SNOPT (default) or IPOPT (``MpcSettings.nl_solver``).
Why SNOPT by default, measured on the default cycle (kinematic plant, +0.5 m, N = 10, whole
cycle, `wl-drake run --controller nl [--settings nl_solver: ipopt]`): Drake gives IPOPT no
Hessian, and its L-BFGS approximation meets the Lagrangian curvature of the dynamics times
the large multipliers that Q_f = 10 Q produces; even with the variables scaled to a unit cost
Hessian, IPOPT hit its iteration limit on 58 of 200 steps (median 110 ms per step, mean error
0.066 m), while SNOPT solved every step (median 5.7 ms, p95 12 ms, mean error 0.058 m).

One program per representation is
built once (front-axle while the plan drives forward, rear-axle while it reverses,
as in :mod:`wl_drake.control.tracker`); per step only the linear cost term, the bounds on
x_0 and the first rate row change. Warm start: the previous solution shifted by one
step, rolled out through the model from the measured state (dynamically consistent).
The dynamics of all N steps are one vectorised constraint with analytic gradients.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.error_frame import augment, error_frame, speed_lag_alpha
from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.model.kinematics import (
    VehicleParams,
    f_rear_batch,
    front_to_rear,
    jacobians_rear,
    rear_to_front,
)
from wl_drake.planning.planner import _chain, _values


def _offset_jacobian(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Dh (K, 4, 4) of the front-axle offset h(theta, gamma) = rear_to_front(x) - x."""
    th, ga = x[:, 2], x[:, 3]
    D = np.zeros((len(x), 4, 4))
    D[:, 0, 2] = -p.L_r * np.sin(th) - p.L_f * np.sin(th + ga)
    D[:, 0, 3] = -p.L_f * np.sin(th + ga)
    D[:, 1, 2] = p.L_r * np.cos(th) + p.L_f * np.cos(th + ga)
    D[:, 1, 3] = p.L_f * np.cos(th + ga)
    return D


class _Defects:
    """x_{i+1} - G(x_i, u_i), i < N, over variables [x_0..x_N, u_0..u_{N-1}].

    Rear representation: G = x + Ts f_rear(x, u) (eq. 3). Front representation: the same
    Euler step of the rear-axle model written in front-axle coordinates,
    ``G(y, u) = F(F^-1(y) + Ts f_rear(F^-1(y), u))`` with ``F = rear_to_front``, so that the
    plan (Euler-consistent in the rear representation) is an exact solution at zero error.
    An Euler step of ``f_front`` differs from it by O(Ts^2) (~1e-3 m per step here), which
    made NL-MPC correct a perfectly tracked plan. With ``F(x) = x + h(theta, gamma)``:
    ``dG/dy = (I + Dh(x+)) (I + Ts A_r(x)) (I - Dh(x))``, ``dG/du = (I + Dh(x+)) Ts B_r(x)``.
    """

    def __init__(self, N: int, Ts: float, p: VehicleParams, front: bool, alpha: float = 0.0):
        self.N, self.Ts, self.p, self.front, self.alpha = N, Ts, p, front, alpha
        n = self.n = 5 if alpha > 0.0 else 4
        nx = n * (N + 1)
        self.nvar = nx + 2 * N
        # Row n i + r depends on all of x_i, on x_{i+1}[r] and on u_i.
        self.sparsity = [
            (n * i + r, c)
            for i in range(N)
            for r in range(n)
            for c in [n * i + j for j in range(n)] + [n * (i + 1) + r, nx + 2 * i, nx + 2 * i + 1]
        ]
        J = np.zeros((n * N, self.nvar))
        for i in range(N):
            J[n * i:n * i + n, n * (i + 1):n * (i + 2)] = np.eye(n)
        self._J0 = J

    def _kinematic_input(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """[v, gdot] that drives the kinematics: the speed state under the lag model."""
        return np.column_stack([x[:, 4], u[:, 1]]) if self.n == 5 else u

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """G(x, u) for K knots (K, n)."""
        p = self.p
        uk = self._kinematic_input(x, u)
        xr = front_to_rear(x[:, :4].T, p).T if self.front else x[:, :4]
        xr_next = xr + self.Ts * f_rear_batch(xr, uk, p)
        nxt = rear_to_front(xr_next.T, p).T if self.front else xr_next
        if self.n == 5:
            nxt = np.column_stack([nxt, x[:, 4] + self.alpha * (u[:, 0] - x[:, 4])])
        return nxt

    def __call__(self, z):
        zv = _values(z)
        N, Ts, p, n = self.N, self.Ts, self.p, self.n
        x = zv[:n * (N + 1)].reshape(N + 1, n)
        u = zv[n * (N + 1):].reshape(N, 2)
        value = (x[1:] - self.step(x[:-1], u)).ravel()
        if z.dtype != object:
            return value
        uk = self._kinematic_input(x[:-1], u)
        xr = front_to_rear(x[:-1, :4].T, p).T if self.front else x[:-1, :4]
        A, B = jacobians_rear(xr, uk, p)
        Gx = np.eye(4) + Ts * A
        Gu = Ts * B
        if self.front:
            xr_next = xr + Ts * f_rear_batch(xr, uk, p)
            Dn = np.eye(4) + _offset_jacobian(xr_next, p)
            Gx = Dn @ Gx @ (np.eye(4) - _offset_jacobian(xr, p))
            Gu = Dn @ Gu
        if n == 5:
            Gx, Gu = augment(Gx, Gu, self.alpha)
        J = self._J0.copy()
        nx = n * (N + 1)
        for i in range(N):
            J[n * i:n * i + n, n * i:n * i + n] = -Gx[i]
            J[n * i:n * i + n, nx + 2 * i:nx + 2 * i + 2] = -Gu[i]
        return _chain(z, value, J)


class _Program:
    """The NLP of one representation, built once."""

    def __init__(self, s: MpcSettings, p: VehicleParams, Ts: float, front: bool):
        N = s.horizon
        n = s.state_dim
        prog = self.prog = MathematicalProgram()
        self.X = prog.NewContinuousVariables(N + 1, n, "x")
        self.U = prog.NewContinuousVariables(N, 2, "u")
        self.S = prog.NewContinuousVariables(N, "s")
        w = np.tile(s.state_weight, N)
        w[-n:] = s.terminal_weight
        self.w_x = w
        self.w_u = np.tile(s.input_weight, N)
        self.cost_vars = np.concatenate([self.X[1:].ravel(), self.U.ravel(), self.S])
        diag = np.concatenate([2 * w, 2 * self.w_u, np.full(N, 2 * s.gamma_slack_quadratic)])
        self._b = np.concatenate([np.zeros(n * N + 2 * N), np.full(N, s.gamma_slack_linear)])
        self.cost = prog.AddQuadraticCost(np.diag(diag), self._b.copy(), self.cost_vars, is_convex=True)
        self.x0 = prog.AddBoundingBoxConstraint(np.zeros(n), np.zeros(n), self.X[0])
        prog.AddBoundingBoxConstraint(np.tile(-p.input_max, N), np.tile(p.input_max, N), self.U.ravel())
        prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), self.S)
        g = self.X[1:, 3]
        I = np.eye(N)
        prog.AddLinearConstraint(np.hstack([I, -I]), np.full(N, -np.inf), np.full(N, p.gamma_max), np.concatenate([g, self.S]))
        prog.AddLinearConstraint(np.hstack([I, I]), np.full(N, -p.gamma_max), np.full(N, np.inf), np.concatenate([g, self.S]))
        self.rate = None
        if s.formulation == "physical":
            Dm = np.eye(2 * N) - np.eye(2 * N, k=-2)
            step = np.tile(p.input_rate_max * Ts, N)
            self._rate_step = step
            self.rate = prog.AddLinearConstraint(Dm, -step, step, self.U.ravel())
        # The cost weights span 1e-2..1e5: without scaling, L-BFGS needs hundreds of
        # iterations. Scale each variable by 1/sqrt(its weight) so IPOPT sees Hessian ~ 2 I.
        # (The unweighted speed state of the lag model keeps scale 1.)
        for var, wt in zip(self.cost_vars, diag / 2.0):
            prog.SetVariableScaling(var, float(1.0 / np.sqrt(wt)) if wt > 0 else 1.0)
        self.defects = _Defects(N, Ts, p, front, speed_lag_alpha(s, Ts))
        b = prog.AddConstraint(self.defects, np.zeros(n * N), np.zeros(n * N),
                               np.concatenate([self.X.ravel(), self.U.ravel()]), description="dynamics")
        b.evaluator().SetGradientSparsityPattern(self.defects.sparsity)
        self.options = SolverOptions()
        if s.nl_solver == "snopt":
            sid = SnoptSolver.id()
            self.options.SetOption(sid, "Major optimality tolerance", 1e-5)
            self.options.SetOption(sid, "Major iterations limit", int(s.nl_max_iterations))
        else:
            sid = IpoptSolver.id()
            for k, v in {
                "tol": 1e-4,
                "acceptable_tol": 1e-3,
                "acceptable_iter": 3,
                "max_iter": int(s.nl_max_iterations),
                "max_wall_time": float(s.nl_max_time_s),
                "print_level": 0,
                "bound_push": 1e-6,
                "bound_frac": 1e-6,
                "spral_scaling": "none",
                "spral_nemin": 4,
                "mu_strategy": "adaptive",
                "limited_memory_initialization": "constant",
                "limited_memory_init_val": 2.0,
            }.items():
                self.options.SetOption(sid, k, v)


class NlMpc(TrackerCore):
    """NL-MPC: IPOPT on the nonlinear Euler model, warm-started from the shifted solution."""

    name = "nl"

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float):
        super().__init__(settings, vehicle, Ts)
        self.programs = {front: _Program(settings, vehicle, Ts, front) for front in (False, True)}
        self.solver = SnoptSolver() if settings.nl_solver == "snopt" else IpoptSolver()
        self._prev_u: np.ndarray | None = None

    def step(self, window: NominalWindow, x_meas: np.ndarray, u_last: np.ndarray,
             v_meas: float | None = None) -> StepOutcome:
        s, p, N, n = self.settings, self.vehicle, self.settings.horizon, self.settings.state_dim
        frame = error_frame(window, x_meas, s, p, self.Ts, v_meas)
        P = self.programs[frame.front]
        x_nom = frame.x_nom
        x_start = frame.x_meas
        if n == 5:
            x_nom = np.column_stack([x_nom, np.append(frame.u_lin[:, 0], window.u_end[0])])
            x_start = np.append(x_start, frame.u_lin[0, 0] + frame.x_e0[4])
        # Linear cost term -2 W x* (and -2 R u*), slack term fixed.
        b = P._b.copy()
        b[:n * N] = -2.0 * P.w_x * x_nom[1:].ravel()
        b[n * N:(n + 2) * N] = -2.0 * P.w_u * frame.u_nom.ravel()
        P.cost.evaluator().UpdateCoefficients(P.cost.evaluator().Q(), b, 0.0, is_convex=True)
        P.x0.evaluator().set_bounds(x_start, x_start)
        if P.rate is not None:
            lo, hi = -P._rate_step.copy(), P._rate_step.copy()
            lo[:2] += u_last
            hi[:2] += u_last
            P.rate.evaluator().set_bounds(lo, hi)
        # Warm start: shifted previous inputs (the nominal at the first step), rolled out.
        if self._prev_u is None:
            u_guess = frame.u_nom.copy()
        else:
            u_guess = np.vstack([self._prev_u[1:], frame.u_nom[-1:]])
        u_guess = np.clip(u_guess, -p.input_max, p.input_max)
        x_guess = np.empty((N + 1, n))
        x_guess[0] = x_start
        for i in range(N):
            x_guess[i + 1] = P.defects.step(x_guess[i:i + 1], u_guess[i:i + 1])[0]
        # By variable, not by position: Drake orders a matrix of variables column-major.
        guess = np.zeros(P.prog.num_vars())
        P.prog.SetDecisionVariableValueInVector(P.X, x_guess, guess)
        P.prog.SetDecisionVariableValueInVector(P.U, u_guess, guess)
        P.prog.SetDecisionVariableValueInVector(P.S, np.maximum(np.abs(x_guess[1:, 3]) - p.gamma_max, 0.0), guess)
        t0 = time.perf_counter()
        result = self.solver.Solve(P.prog, guess, P.options)
        elapsed = time.perf_counter() - t0
        status = result.get_solution_result().name
        ok = result.is_success()
        if ok and elapsed > s.nl_max_time_s:
            ok, status = False, f"time limit exceeded ({elapsed:.2f} s > {s.nl_max_time_s:g} s)"
        u = result.GetSolution(P.U)
        if not ok or not np.all(np.isfinite(u)):
            self._prev_u = None
            return StepOutcome(np.full((N, 2), np.nan), False, status, frame.front)
        self._prev_u = u
        return StepOutcome(u, True, status, frame.front)
