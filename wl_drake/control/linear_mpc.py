"""The tracker core of LPV- and LTI-MPC: the error frame, the error dynamics, the QP of :mod:`~wl_drake.control.linear_qp`.

Per step: the window in the representation tracked (:func:`~wl_drake.control.error_frame.error_frame`),
the Jacobians at the subclass's linearisation points with the prediction model of the half
(:class:`~wl_drake.control.error_frame.ErrorDynamics`), the known affine terms (the model's input offset,
the estimated disturbances: :func:`~wl_drake.control.disturbance.affine_terms`), then one QP solve.
"""

from __future__ import annotations

import numpy as np

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.disturbance import affine_terms, steady_targets
from wl_drake.control.error_frame import ErrorDynamics, ErrorFrame, error_frame
from wl_drake.control.linear_qp import LinearMpcQp
from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.model import Rectangle, VehicleParams, jacobians_front, jacobians_rear


class LinearMpc(TrackerCore):
    """A tracker that solves :class:`LinearMpcQp`; subclasses choose where to linearise."""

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
        self.qp = LinearMpcQp(settings, vehicle, Ts, self.obstacles)
        self._dynamics = {}  # (front, K, half) -> ErrorDynamics

    def linearisation_points(self, frame: ErrorFrame, u_last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (K, 4) and inputs (K, 2) in the frame's representation; K = N, or 1 for one
        point held over the horizon."""
        raise NotImplementedError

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
        # A convex QP needs no warm start: ``warm_start`` is ignored.
        actuator = self.actuators[window.payload]
        z_est, dist = self.split_estimate(estimate, actuator)
        frame = error_frame(window, x_meas, self.settings, self.vehicle, self.Ts, v_meas, actuator, z_est)
        x_lin, u_lin = self.linearisation_points(frame, np.asarray(u_last, float))
        key = (frame.front, len(x_lin), window.payload)
        dynamics = self._dynamics.get(key)
        if dynamics is None:
            dynamics = self._dynamics[key] = ErrorDynamics(len(x_lin), self.Ts, actuator)
        A, B = dynamics(jacobians_front if frame.front else jacobians_rear, x_lin, u_lin, self.vehicle)
        N = self.settings.horizon
        offset = dynamics.input_offset(frame.w_offset)
        c = affine_terms(offset, dist, frame, dynamics.dfdu, self.vehicle, self.Ts)
        target = steady_targets(dist, frame, dynamics.dfdx)
        if len(A) != N:  # one point held over the horizon
            A, B = np.broadcast_to(A, (N,) + A.shape[1:]), np.broadcast_to(B, (N,) + B.shape[1:])
        sol = self.qp.solve(
            frame.x_e0,
            A,
            B,
            frame.u_nom,
            window.x[:, 3],
            u_last,
            x_nom=frame.x_nom,
            front=frame.front,
            c=c,
            target=target,
            obstacles=self.obstacles_of(window),
        )
        return StepOutcome(frame.u_nom + sol.u_e, sol.success, sol.status, frame.front)
