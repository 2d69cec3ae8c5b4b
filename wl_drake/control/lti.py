"""Adaptive LTI-MPC, the paper's baseline (Sec. 1 and 4).

The same QP, weights and constraints as LPV-MPC (:class:`wl_drake.lpv_mpc.LinearMpcQp`),
in the same error coordinates and with the same representation switch, but one
(A, B) held constant over the horizon::

    A = I + Ts df/dx(x_op, u_op),  B = Ts df/du(x_op, u_op)

The linearisation point is a setting (``MpcSettings.lti.linearization``):
``operating`` (default; the measured state and the last applied input, as the paper
describes adaptive LTI-MPC) or ``nominal`` (the planned knot k). The LTI/LPV error
ratio depends strongly on this choice, so the metrics record it.
"""

from __future__ import annotations

import numpy as np

from wl_drake.control.error_frame import ErrorFrame
from wl_drake.control.linear_mpc import LinearMpc


class LtiMpc(LinearMpc):
    """Adaptive LTI-MPC: one Jacobian pair at the operating point, held over the horizon."""

    name = "lti"
    label = "LTI-MPC"

    @classmethod
    def metrics(cls, settings) -> dict:
        return {"lti_linearization": settings.lti.linearization}

    def linearisation_points(self, frame: ErrorFrame, u_last: np.ndarray):
        if self.settings.lti.linearization == "operating":
            u_op = u_last.copy()
            i = frame.actuator.speed_index
            if i is not None:
                u_op[0] = frame.z_nom[0, i] + frame.x_e0[4 + i]  # the measured speed drives the kinematics
            x_op = frame.x_meas
        else:
            x_op, u_op = frame.x_nom[0], frame.u_lin[0]
        return x_op[None], u_op[None]
