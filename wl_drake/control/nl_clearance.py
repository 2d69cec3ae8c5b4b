r"""NL-MPC's clearance constraints (issue 13): the planner's obstacle constraints in their nonlinear form.

For each step i = 1..N, axle point j (rear axle, joint, front axle) and obstacle m::

    sd_jm(x_i) + c_i >= margin,   c_i >= 0

with the signed distances of :func:`~wl_drake.optim.clearance.axle_clearances` (the planner's and
the LPV/LTI rows' own), in the representation of the program, one slack per step penalised like
the QP's (``obstacle_slack_linear`` sum(c) + ``obstacle_slack_quadratic`` ||c||^2): the same margin
and the same exact-penalty form in all three trackers.
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import chain, values
from wl_drake.optim.clearance import axle_clearances


class ClearanceConstraint:
    """``sd_jm(x_i) + c_i`` over the variables ``[x_1..x_N (4 each, the pose part), c_1..c_N]``; a Drake
    constraint evaluator with analytic gradients (rows step-major, then point, then obstacle)."""

    def __init__(self, N: int, p: VehicleParams, obstacles: list[Rectangle], *, front: bool):
        self.N, self.p, self.obstacles, self.front = N, p, list(obstacles), front
        self.rows_per_step = 3 * len(self.obstacles)
        self.nout = N * self.rows_per_step
        self.nvar = 4 * N + N
        r = self.rows_per_step
        self.sparsity = [
            (i * r + k, c)
            for i in range(N)
            for k in range(r)
            for c in [4 * i, 4 * i + 1, 4 * i + 2, 4 * i + 3, 4 * N + i]
        ]

    def __call__(self, z):
        zv = values(z)
        N, r = self.N, self.rows_per_step
        x = zv[: 4 * N].reshape(N, 4)
        c = zv[4 * N :]
        sd, grad = axle_clearances(x, self.p, self.obstacles, front=self.front, gradient=z.dtype == object)
        value = (sd.reshape(N, r) + c[:, None]).ravel()
        if z.dtype != object:
            return value
        J = np.zeros((self.nout, self.nvar))
        g = grad.reshape(N, r, 4)
        for i in range(N):
            J[i * r : (i + 1) * r, 4 * i : 4 * i + 4] = g[i]
            J[i * r : (i + 1) * r, 4 * N + i] = 1.0
        return chain(z, value, J)
