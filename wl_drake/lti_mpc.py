"""Adaptive LTI-MPC, the paper's baseline (Sec. 1 and 4).

The same QP, weights and constraints as LPV-MPC (:class:`wl_drake.lpv_mpc.LinearMpcQp`),
in the same error coordinates and with the same representation switch, but one
(A, B) held constant over the horizon::

    A = I + Ts df/dx(x_op, u_op),  B = Ts df/du(x_op, u_op)

The linearisation point is a setting (``MpcSettings.lti_linearization``):
``operating`` (default; the measured state and the last applied input, as the paper
describes adaptive LTI-MPC) or ``nominal`` (the planned knot k). The LTI/LPV error
ratio depends strongly on this choice, so the metrics record it.
"""

from __future__ import annotations

import numpy as np

from wl_drake.lpv_mpc import LinearMpcQp
from wl_drake.model import VehicleParams, jacobians_front, jacobians_rear
from wl_drake.mpc_settings import MpcSettings
from wl_drake.tracker import StepOutcome, TrackerCore, augment, error_frame
from wl_drake.trajectory_source import NominalWindow


class LtiMpc(TrackerCore):
    """Adaptive LTI-MPC: one Jacobian pair at the operating point, tiled over the horizon."""

    name = "lti"

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float):
        super().__init__(settings, vehicle, Ts)
        self.qp = LinearMpcQp(settings, vehicle, Ts)
        self._eye = np.eye(4)

    def step(self, window: NominalWindow, x_meas: np.ndarray, u_last: np.ndarray,
             v_meas: float | None = None) -> StepOutcome:
        frame = error_frame(window, x_meas, self.settings, self.vehicle, self.Ts, v_meas)
        jac = jacobians_front if frame.front else jacobians_rear
        if self.settings.lti_linearization == "operating":
            u_op = np.asarray(u_last, float).copy()
            if frame.alpha > 0.0:
                u_op[0] = frame.u_lin[0, 0] + frame.x_e0[4]  # the measured speed drives the kinematics
            x_op = frame.x_meas
        else:
            x_op, u_op = frame.x_nom[0], frame.u_lin[0]
        dfdx, dfdu = jac(x_op, u_op, self.vehicle)
        N = self.settings.horizon
        A = np.broadcast_to(self._eye + self.Ts * dfdx, (N, 4, 4))
        B = np.broadcast_to(self.Ts * dfdu, (N, 4, 2))
        if frame.alpha > 0.0:
            A, B = augment(np.array(A), np.array(B), frame.alpha)
        sol = self.qp.solve(frame.x_e0, A, B, frame.u_nom, window.x[:, 3], u_last)
        return StepOutcome(frame.u_nom + sol.u_e, sol.success, sol.status, frame.front)
