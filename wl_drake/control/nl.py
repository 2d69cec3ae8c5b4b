r"""Nonlinear MPC tracker, the paper's other baseline (Sec. 4).

The same cost and constraints as LPV-MPC (:mod:`wl_drake.control.linear_qp`) on the full nonlinear
Euler model of the chosen representation instead of its linearisation::

    min  sum_{i=1}^{N-1} ||Q (x_i - x*_i)||^2 + ||Q_f (x_N - x*_N)||^2 + sum_{i<N} ||R (u_i - u*_i)||^2
         + w2 ||s||^2 + w1 sum(s)
    s.t. x_{i+1} = x_i + Ts f(x_i, u_i),  x_0 = measured state        (eq. 3; :class:`~wl_drake.optim.EulerDefects`)
         |u_i| <= u_max;  |u_i - u_{i-1}| <= [a_max, gddot_max] Ts ('physical')
         |gamma_i| <= gamma_max + s_i, s_i >= 0
         sd_jm(x_i) + c_i >= margin, c_i >= 0    (with ``obstacle_rows``: :mod:`~wl_drake.control.nl_clearance`)

solved through ``MathematicalProgram`` with SNOPT (default) or IPOPT (``MpcSettings.nl.solver``):
Drake gives IPOPT no Hessian, and its L-BFGS approximation meets the Lagrangian curvature of
the dynamics times the large multipliers of Q_f = 10 Q (docs/performance.md measures both).

One program per representation is
built once (front-axle while the plan drives forward, rear-axle while it reverses,
as in :mod:`wl_drake.control.tracker`); per step only the linear cost term, the bounds on
x_0 and the first rate row change. Warm start: the previous step's solution (held in the
tracker's Context and passed in as ``warm_start``) shifted by one step, rolled out through the
model from the measured state (dynamically consistent).
The dynamics of all N steps are one vectorised constraint with analytic gradients.
"""

from __future__ import annotations

import numpy as np
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.disturbance import affine_terms, steady_targets
from wl_drake.control.error_frame import error_frame
from wl_drake.control.nl_clearance import ClearanceConstraint
from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.errors import UserError
from wl_drake.model import ActuatorModel, Rectangle, VehicleParams, jacobians_front, jacobians_rear
from wl_drake.optim import EulerDefects, ipopt_options, machine_clearances, snopt_options, solve


class _Program:
    """The NLP of one representation, built once."""

    def __init__(
        self,
        s: MpcSettings,
        p: VehicleParams,
        Ts: float,
        front: bool,
        actuator: ActuatorModel,
        obstacles: list[Rectangle] = (),
    ):
        N = s.horizon
        n = 4 + actuator.m
        prog = self.prog = MathematicalProgram()
        self.X = prog.NewContinuousVariables(N + 1, n, "x")
        self.U = prog.NewContinuousVariables(N, 2, "u")
        self.S = prog.NewContinuousVariables(N, "s")
        self.C, self.clear = None, None
        if obstacles:
            # The clearance constraints and their slacks (nl_clearance.py): the same margin and penalty as the QP's.
            self.C = prog.NewContinuousVariables(N, "c")
            prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), self.C)
            prog.AddQuadraticCost(
                2.0 * s.obstacle_slack_quadratic * np.eye(N),
                np.full(N, s.obstacle_slack_linear),
                self.C,
                is_convex=True,
            )
            clear = self.clear = ClearanceConstraint(N, p, obstacles, front=front, model=s.obstacle_rows_model)
            b = prog.AddConstraint(
                clear,
                np.full(clear.nout, s.rows_margin()),
                np.full(clear.nout, np.inf),
                np.concatenate([self.X[1:, :4].ravel(), self.C]),
                description="clearance",
            )
            b.evaluator().SetGradientSparsityPattern(clear.sparsity)
        w = np.tile(s.state_weight(actuator.m), N)
        w[-n:] = s.terminal_weight(actuator.m)
        self.w_x = w
        self.w_u = np.tile(s.input_weight, N)
        self.w_rate = s.rate_weight
        self.cost_vars = np.concatenate([self.X[1:].ravel(), self.U.ravel(), self.S])
        diag = np.concatenate([2 * w, 2 * self.w_u, np.full(N, 2 * s.gamma_slack_quadratic)])
        self._b = np.concatenate([np.zeros(n * N + 2 * N), np.full(N, s.gamma_slack_linear)])
        self.cost = prog.AddQuadraticCost(np.diag(diag), self._b.copy(), self.cost_vars, is_convex=True)
        # The input-rate cost sum_i ||R_rate (u_i - u_{i-1})||^2 (u_{-1} the command in force) on lifted
        # variables d_i = u_i - u_{i-1}: a diagonal cost Hessian, as the planner's (a banded one on u
        # made SNOPT ~7x slower; ../shared/notes/planner-ipopt.md has the same finding for IPOPT).
        self.D, self.lift = None, None
        if np.any(self.w_rate):
            self.D = prog.NewContinuousVariables(N, 2, "d")
            Dm = np.eye(2 * N) - np.eye(2 * N, k=-2)
            self.lift = prog.AddLinearEqualityConstraint(
                np.hstack([np.eye(2 * N), -Dm]), np.zeros(2 * N), np.concatenate([self.D.ravel(), self.U.ravel()])
            )
            w_d = np.tile(self.w_rate, N)
            prog.AddQuadraticCost(np.diag(2.0 * w_d), np.zeros(2 * N), self.D.ravel(), is_convex=True)
            for var, wt in zip(self.D.ravel(), w_d):
                prog.SetVariableScaling(var, float(1.0 / np.sqrt(wt)) if wt > 0 else 1.0)
        self.x0 = prog.AddBoundingBoxConstraint(np.zeros(n), np.zeros(n), self.X[0])
        prog.AddBoundingBoxConstraint(np.tile(-p.input_max, N), np.tile(p.input_max, N), self.U.ravel())
        prog.AddBoundingBoxConstraint(np.zeros(N), np.full(N, np.inf), self.S)
        g = self.X[1:, 3]
        I = np.eye(N)
        prog.AddLinearConstraint(
            np.hstack([I, -I]), np.full(N, -np.inf), np.full(N, p.gamma_max), np.concatenate([g, self.S])
        )
        prog.AddLinearConstraint(
            np.hstack([I, I]), np.full(N, -p.gamma_max), np.full(N, np.inf), np.concatenate([g, self.S])
        )
        self.rate = None
        if s.formulation == "physical":
            Dm = np.eye(2 * N) - np.eye(2 * N, k=-2)
            step = np.tile(p.input_rate_max * Ts, N)
            self._rate_step = step
            self.rate = prog.AddLinearConstraint(Dm, -step, step, self.U.ravel())
        # The cost weights span 1e-2..1e5: without scaling, L-BFGS needs hundreds of
        # iterations. Scale each variable by 1/sqrt(its weight) so IPOPT sees Hessian ~ 2 I.
        # (The unweighted actuator states keep scale 1.)
        for var, wt in zip(self.cost_vars, diag / 2.0):
            prog.SetVariableScaling(var, float(1.0 / np.sqrt(wt)) if wt > 0 else 1.0)
        self.defects = EulerDefects(N, Ts, p, front=front, actuator=actuator)
        self.dynamics = b = prog.AddConstraint(
            self.defects,
            np.zeros(n * N),
            np.zeros(n * N),
            np.concatenate([self.X.ravel(), self.U.ravel()]),
            description="dynamics",
        )
        b.evaluator().SetGradientSparsityPattern(self.defects.sparsity)
        self.disturbed = False  # the defects' bounds carry a disturbance
        if s.nl.solver == "snopt":
            self.options = snopt_options(
                **{"Major optimality tolerance": 1e-5, "Major iterations limit": int(s.nl.max_iterations)}
            )
        else:
            self.options = ipopt_options(
                tol=1e-4,
                acceptable_tol=1e-3,
                acceptable_iter=3,
                max_iter=int(s.nl.max_iterations),
                mu_strategy="adaptive",
            )


class NlMpc(TrackerCore):
    """NL-MPC: the nonlinear Euler model through SNOPT (or IPOPT), warm-started from the shifted solution."""

    name = "nl"
    label = "NL-MPC"

    @classmethod
    def solver_name(cls, settings: MpcSettings) -> str:
        return settings.nl.solver

    def __init__(
        self,
        settings: MpcSettings,
        vehicle: VehicleParams,
        Ts: float,
        *,
        obstacles: list[Rectangle] = (),
        actuators=None,
    ):
        super().__init__(settings, vehicle, Ts, obstacles=obstacles, actuators=actuators)
        rows = self.obstacles if settings.obstacle_rows else []
        # One program per representation and payload (the loaded and empty prediction models differ).
        self.programs = {
            (front, payload): _Program(settings, vehicle, Ts, front, self.actuators[payload], rows)
            for front in (False, True)
            for payload in (0, 1)
        }
        self.solver = SnoptSolver() if settings.nl.solver == "snopt" else IpoptSolver()

    def step(
        self,
        window: NominalWindow,
        x_meas: np.ndarray,
        u_last: np.ndarray,
        v_meas: float | None = None,
        *,
        warm_start: np.ndarray | None = None,
        estimate: np.ndarray | None = None,
    ) -> StepOutcome:
        s, p, N = self.settings, self.vehicle, self.settings.horizon
        actuator = self.actuators[window.payload]
        n = 4 + actuator.m
        z_est, dist = self.split_estimate(estimate, actuator)
        frame = error_frame(window, x_meas, s, p, self.Ts, v_meas, actuator, z_est)
        P = self.programs[(frame.front, window.payload)]
        if P.clear is not None and P.clear.obstacles is not (obstacles := self.obstacles_of(window)):
            P.clear.set_obstacles(obstacles)  # the site in force (a shift's moved truck), as many rows
        elif P.clear is None and s.obstacle_rows and window.obstacles:
            raise UserError(  # not a failed step (the tracker would fall back on every one): a wrong build
                "mpc.obstacle_rows: NL-MPC was built without obstacles, so its programs have no clearance rows "
                "for the site in force; build it with the site's obstacles"
            )
        x_nom = frame.x_nom
        x_start = frame.x_meas
        if actuator.m:
            x_nom = np.column_stack([x_nom, frame.z_nom])
            x_start = np.append(x_start, frame.z_nom[0] + frame.x_e0[4:])
        # The disturbance estimate enters the defects: x_{i+1} - G(x_i, u_i) = c_i (the model's input
        # offset is not needed: the nonlinear model runs the actuator model itself).
        target = None
        if dist is not None and np.any(dist):
            jac = jacobians_front if frame.front else jacobians_rear
            dfdx, dfdu = jac(frame.x_nom[:-1], frame.u_lin, p)
            c = affine_terms(None, dist, frame, dfdu, p, self.Ts).ravel()
            P.dynamics.evaluator().set_bounds(c, c)
            P.disturbed = True
            target = steady_targets(dist, frame, dfdx)
        elif P.disturbed:
            P.dynamics.evaluator().set_bounds(np.zeros(n * N), np.zeros(n * N))
            P.disturbed = False
        # Linear cost term -2 W x* (and -2 R u*, -2 R_rate u_last on u_0), slack term fixed.
        b = P._b.copy()
        b[: n * N] = -2.0 * P.w_x * (x_nom[1:] if target is None else x_nom[1:] + target).ravel()
        b[n * N : (n + 2) * N] = -2.0 * P.w_u * frame.u_nom.ravel()
        if P.lift is not None:  # d_0 = u_0 - u_last
            rhs = np.zeros(2 * N)
            rhs[:2] = -np.asarray(u_last, float)
            P.lift.evaluator().set_bounds(rhs, rhs)
        P.cost.evaluator().UpdateCoefficients(P.cost.evaluator().Q(), b, 0.0, is_convex=True)
        P.x0.evaluator().set_bounds(x_start, x_start)
        if P.rate is not None:
            lo, hi = -P._rate_step.copy(), P._rate_step.copy()
            lo[:2] += u_last
            hi[:2] += u_last
            P.rate.evaluator().set_bounds(lo, hi)
        # Warm start: shifted previous inputs (the nominal at the first step), rolled out.
        if warm_start is None:
            u_guess = frame.u_nom.copy()
        else:
            u_guess = np.vstack([warm_start[1:], frame.u_nom[-1:]])
        u_guess = np.clip(u_guess, -p.input_max, p.input_max)
        x_guess = np.empty((N + 1, n))
        x_guess[0] = x_start
        for i in range(N):
            x_guess[i + 1] = P.defects.step(x_guess[i : i + 1], u_guess[i : i + 1])[0]
            if P.disturbed:
                x_guess[i + 1] += c[n * i : n * (i + 1)]
        # By variable, not by position: Drake orders a matrix of variables column-major.
        guess = np.zeros(P.prog.num_vars())
        P.prog.SetDecisionVariableValueInVector(P.X, x_guess, guess)
        P.prog.SetDecisionVariableValueInVector(P.U, u_guess, guess)
        P.prog.SetDecisionVariableValueInVector(P.S, np.maximum(np.abs(x_guess[1:, 3]) - p.gamma_max, 0.0), guess)
        if P.D is not None:
            P.prog.SetDecisionVariableValueInVector(P.D, np.diff(np.vstack([u_last, u_guess]), axis=0), guess)
        if P.C is not None:
            sd, _ = machine_clearances(
                x_guess[1:, :4], p, P.clear.obstacles, s.obstacle_rows_model, front=frame.front, gradient=False
            )
            P.prog.SetDecisionVariableValueInVector(P.C, np.maximum(s.rows_margin() - sd.min(axis=1), 0.0), guess)
        # The solve ends on its iteration cap (``nl.max_iterations``), never on the wall clock: a step's
        # outcome is a function of its inputs, whatever the machine's load.
        result = solve(self.solver, P.prog, guess, P.options)
        status = result.get_solution_result().name
        ok = result.is_success()
        u = result.GetSolution(P.U)
        if not ok or not np.all(np.isfinite(u)):
            return StepOutcome(np.full((N, 2), np.nan), False, status, frame.front)
        return StepOutcome(u, True, status, frame.front)
