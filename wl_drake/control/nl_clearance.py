r"""NL-MPC's clearance constraints (issue 13): the planner's obstacle constraints in their nonlinear form.

For each step i = 1..N and row j of ``MpcSettings.obstacle_rows_model`` ('points': each axle point to
each obstacle; 'outline': the corners of each part against each obstacle and the obstacles' corners
against each part)::

    sd_j(x_i) + c_i >= margin,   c_i >= 0

with the signed distances of :func:`~wl_drake.optim.machine_clearances` (the planner's and the
LPV/LTI rows' own), in the representation of the program, one slack per step penalised like the QP's
(``obstacle_slack_linear`` sum(c) + ``obstacle_slack_quadratic`` ||c||^2): the same rows, margin
(``MpcSettings.rows_margin``) and exact-penalty form in all three trackers.
"""

from __future__ import annotations

import numpy as np

from wl_drake.errors import UserError
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import chain, machine_clearances, values


class ClearanceConstraint:
    """``sd_j(x_i) + c_i`` over the variables ``[x_1..x_N (4 each, the pose part), c_1..c_N]``; a Drake
    constraint evaluator with analytic gradients (rows step-major, then the model's rows in order)."""

    def __init__(self, N: int, p: VehicleParams, obstacles: list[Rectangle], *, front: bool, model: str = "points"):
        self.N, self.p, self.obstacles, self.front, self.model = N, p, list(obstacles), front, model
        self.rows_per_step = machine_clearances(np.zeros((1, 4)), p, self.obstacles, model, gradient=False)[0].shape[1]
        self.nout = N * self.rows_per_step
        self.nvar = 4 * N + N
        r = self.rows_per_step
        self.sparsity = [
            (i * r + k, c)
            for i in range(N)
            for k in range(r)
            for c in [4 * i, 4 * i + 1, 4 * i + 2, 4 * i + 3, 4 * N + i]
        ]

    def set_obstacles(self, obstacles: list[Rectangle]) -> None:
        """Keep the rows from ``obstacles`` from now on (a working shift's truck placed anew), a parameter
        of the program built once, as a bound is. :class:`~wl_drake.errors.UserError` when they give another
        number of rows: the caller's mistake, which a tracker must not take for a failed step (it catches
        ``ValueError``) and fall back on every step."""
        rows = machine_clearances(np.zeros((1, 4)), self.p, obstacles, self.model, gradient=False)[0].shape[1]
        if rows != self.rows_per_step:
            raise UserError(
                f"obstacles: {rows} clearance rows a step where the NL-MPC program was built for {self.rows_per_step}"
            )
        self.obstacles = obstacles

    def __call__(self, z):
        zv = values(z)
        N, r = self.N, self.rows_per_step
        x = zv[: 4 * N].reshape(N, 4)
        c = zv[4 * N :]
        sd, grad = machine_clearances(
            x, self.p, self.obstacles, self.model, front=self.front, gradient=z.dtype == object
        )
        value = (sd + c[:, None]).ravel()
        if z.dtype != object:
            return value
        J = np.zeros((self.nout, self.nvar))
        g = grad.reshape(N, r, 4)
        for i in range(N):
            J[i * r : (i + 1) * r, 4 * i : 4 * i + 4] = g[i]
            J[i * r : (i + 1) * r, 4 * N + i] = 1.0
        return chain(z, value, J)
