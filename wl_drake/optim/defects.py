r"""Euler defects of the kinematic model (eq. 3) as one vectorised constraint with analytic gradients.

Over variables ``[x_0..x_K, u_0..u_{K-1}]`` the defects ``x_{i+1} - G(x_i, u_i)``, i < K, are zero
on a trajectory of the model. The planner (eq. 4, rear representation, several bindings of K
knots) and NL-MPC (one binding over the horizon, either representation, optionally with a speed
lag) both use this one class.

* Rear representation: ``G = x + Ts f_rear(x, u)`` (eq. 3).
* Front representation: the same Euler step of the rear-axle model written in front-axle
  coordinates, ``G(y, u) = F(F^-1(y) + Ts f_rear(F^-1(y), u))`` with ``F = rear_to_front``, so
  that a plan (Euler-consistent in the rear representation) is an exact solution at zero error.
  With ``F(x) = x + h(theta, gamma)``: ``dG/dy = (I + Dh(x+)) (I + Ts A_r(x)) (I - Dh(x))``,
  ``dG/du = (I + Dh(x+)) Ts B_r(x)``.
* With a prediction model of the actuators (:class:`~wl_drake.model.ActuatorModel`,
  ``z+ = A_z z + B_z u``, ``w = C z + D u``): the state gains z, the input is the command, and
  the kinematics are driven by w (:func:`augment`).
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import ActuatorModel, VehicleParams, f_rear_batch, front_to_rear, jacobians_rear, rear_to_front
from wl_drake.optim.autodiff import chain, values


def augment(Gx: np.ndarray, Gw: np.ndarray, actuator: ActuatorModel) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobians with the actuator states: ``[[Gx, Gw C], [0, A_z]]`` and ``[[Gw D], [B_z]]``."""
    K, m = Gx.shape[0], actuator.m
    A, B, C, D = actuator.matrices
    Ga = np.zeros((K, 4 + m, 4 + m))
    Ga[:, :4, :4] = Gx
    Ga[:, :4, 4:] = Gw @ C
    Ga[:, 4:, 4:] = A
    Gb = np.zeros((K, 4 + m, 2))
    Gb[:, :4] = Gw @ D
    Gb[:, 4:] = B
    return Ga, Gb


def offset_jacobian(x: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Dh (K, 4, 4) of the front-axle offset h(theta, gamma) = rear_to_front(x) - x."""
    th, ga = x[:, 2], x[:, 3]
    D = np.zeros((len(x), 4, 4))
    D[:, 0, 2] = -p.L_r * np.sin(th) - p.L_f * np.sin(th + ga)
    D[:, 0, 3] = -p.L_f * np.sin(th + ga)
    D[:, 1, 2] = p.L_r * np.cos(th) + p.L_f * np.cos(th + ga)
    D[:, 1, 3] = p.L_f * np.cos(th + ga)
    return D


class EulerDefects:
    """``x_{i+1} - G(x_i, u_i)`` for K consecutive knots; a Drake constraint evaluator.

    Call it on the stacked variables ``[x_0..x_K (n (K+1)), u_0..u_{K-1} (2 K)]``, floats or
    AutoDiffXd; :attr:`sparsity` is its gradient sparsity pattern (declare it to the solver).
    """

    def __init__(
        self, K: int, Ts: float, p: VehicleParams, *, front: bool = False, actuator: ActuatorModel | None = None
    ):
        self.K, self.Ts, self.p, self.front = K, Ts, p, front
        self.actuator = actuator = actuator if actuator is not None and actuator.m > 0 else None
        n = self.n = 4 + (actuator.m if actuator is not None else 0)
        nx = n * (K + 1)
        self.nvar = nx + 2 * K
        # Row n i + r depends on all of x_i, on x_{i+1}[r] and on u_i.
        self.sparsity = [
            (n * i + r, c)
            for i in range(K)
            for r in range(n)
            for c in [n * i + j for j in range(n)] + [n * (i + 1) + r, nx + 2 * i, nx + 2 * i + 1]
        ]
        J = np.zeros((n * K, self.nvar))
        for i in range(K):
            J[n * i : n * i + n, n * (i + 1) : n * (i + 2)] = np.eye(n)
        self._J0 = J

    def _kinematic_input(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """[v, gdot] that drives the kinematics: the actuator model's output."""
        return u if self.actuator is None else self.actuator.output(x[:, 4:], u)

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """G(x, u) for K knots (K, n): one Euler step in the chosen representation."""
        p = self.p
        uk = self._kinematic_input(x, u)
        xr = front_to_rear(x[:, :4].T, p).T if self.front else x[:, :4]
        xr_next = xr + self.Ts * f_rear_batch(xr, uk, p)
        nxt = rear_to_front(xr_next.T, p).T if self.front else xr_next
        if self.actuator is not None:
            nxt = np.column_stack([nxt, self.actuator.step(x[:, 4:], u)])
        return nxt

    def __call__(self, z):
        zv = values(z)
        K, Ts, p, n = self.K, self.Ts, self.p, self.n
        x = zv[: n * (K + 1)].reshape(K + 1, n)
        u = zv[n * (K + 1) :].reshape(K, 2)
        if self.front or self.actuator is not None:
            value = (x[1:] - self.step(x[:-1], u)).ravel()
        else:
            # eq. (3) as the planner has always evaluated it (the order of the float operations
            # decides the last bits of the defects, and so of the plan IPOPT returns)
            value = (x[1:] - x[:-1] - Ts * f_rear_batch(x[:-1], u, p)).ravel()
        if z.dtype != object:
            return value
        uk = self._kinematic_input(x[:-1], u)
        xr = front_to_rear(x[:-1, :4].T, p).T if self.front else x[:-1, :4]
        A, B = jacobians_rear(xr, uk, p)
        Gx = np.eye(4) + Ts * A
        Gu = Ts * B
        if self.front:
            xr_next = xr + Ts * f_rear_batch(xr, uk, p)
            Dn = np.eye(4) + offset_jacobian(xr_next, p)
            Gx = Dn @ Gx @ (np.eye(4) - offset_jacobian(xr, p))
            Gu = Dn @ Gu
        if self.actuator is not None:
            Gx, Gu = augment(Gx, Gu, self.actuator)
        J = self._J0.copy()
        nx = n * (K + 1)
        for i in range(K):
            J[n * i : n * i + n, n * i : n * i + n] = -Gx[i]
            J[n * i : n * i + n, nx + 2 * i : nx + 2 * i + 2] = -Gu[i]
        return chain(z, value, J)


class FreeEulerDefects:
    """``x_{i+1} - x_i - h f_rear(x_i, u_i)`` for K consecutive knots with the knot interval ``h`` a
    decision variable (the free-final-time planner): variables ``[x_0..x_K (4 (K+1)), u_0..u_{K-1}
    (2 K), h]``. The Jacobian is :class:`EulerDefects`' with ``Ts = h`` and a column ``-f(x_i, u_i)``
    for ``h``; :attr:`sparsity` as there plus that column."""

    def __init__(self, K: int, p: VehicleParams):
        self.K, self.p = K, p
        nx = 4 * (K + 1)
        self.nvar = nx + 2 * K + 1
        self.sparsity = [
            (4 * i + r, c)
            for i in range(K)
            for r in range(4)
            for c in [4 * i + j for j in range(4)] + [4 * (i + 1) + r, nx + 2 * i, nx + 2 * i + 1, self.nvar - 1]
        ]
        J = np.zeros((4 * K, self.nvar))
        for i in range(K):
            J[4 * i : 4 * i + 4, 4 * (i + 1) : 4 * (i + 2)] = np.eye(4)
        self._J0 = J
        # Where each knot's 4 x 4 and 4 x 2 blocks go, for one vectorised assignment (K a whole gear's
        # knots: a Python loop over them was most of a call).
        i, r, c = np.meshgrid(np.arange(K), np.arange(4), np.arange(4), indexing="ij")
        self._x_at = (4 * i + r, 4 * i + c)
        i, r, c = np.meshgrid(np.arange(K), np.arange(4), np.arange(2), indexing="ij")
        self._u_at = (4 * i + r, nx + 2 * i + c)

    def __call__(self, z):
        zv = values(z)
        K, p = self.K, self.p
        x = zv[: 4 * (K + 1)].reshape(K + 1, 4)
        u = zv[4 * (K + 1) : 4 * (K + 1) + 2 * K].reshape(K, 2)
        h = zv[-1]
        f = f_rear_batch(x[:-1], u, p)
        value = (x[1:] - x[:-1] - h * f).ravel()
        if z.dtype != object:
            return value
        A, B = jacobians_rear(x[:-1], u, p)
        J = self._J0.copy()
        J[self._x_at] = -(np.eye(4) + h * A)
        J[self._u_at] = -h * B
        J[:, -1] = -f.ravel()
        return chain(z, value, J)
