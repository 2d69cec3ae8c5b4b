r"""LPV-MPC tracking of the planned cycle (paper Sec. 3, eq. 5-10, Table 2).

Error dynamics along the plan (eq. 6-9): with ``x_e = x - x*`` and ``u_e = u - u*``::

    x_e(i+1) = A_i x_e(i) + B_i u_e(i),   A_i = I + Ts df/dx(x*_i, u*_i),  B_i = Ts df/du(x*_i, u*_i)

evaluated at the planned knots k..k+N-1 with the exact Jacobians of our model
(:func:`wl_drake.model.jacobians_rear` / :func:`~wl_drake.model.jacobians_front`), not the
paper's printed ones (which drop the theta-dependence of the front representation). The QP
is :class:`~wl_drake.control.linear_qp.LinearMpcQp`.
"""

from __future__ import annotations

import numpy as np

from wl_drake.control.error_frame import ErrorFrame
from wl_drake.control.linear_mpc import LinearMpc


class LpvMpc(LinearMpc):
    """LPV-MPC: (A_i, B_i) scheduled along the planned knots k..k+N-1 (eq. 9)."""

    name = "lpv"
    label = "LPV-MPC"

    def linearisation_points(self, frame: ErrorFrame, u_last: np.ndarray):
        return frame.x_nom[:-1], frame.u_lin
