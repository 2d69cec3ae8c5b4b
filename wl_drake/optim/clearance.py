r"""Clearance of the axle points to the obstacles, with its gradient in the state: shared by the
planner's clearance constraint (eq. 4) and the trackers' clearance rows.

The three points of the machine whose clearance the plan keeps: rear axle ``p_r``, articulation
joint ``p_j`` and front axle ``p_f``. With ``e(a) = [cos a, sin a]`` and ``n(a) = [-sin a, cos a]``::

    rear-axle state  [x_r, y_r, theta, gamma]:  p_r = [x_r, y_r],  p_j = p_r + L_r e(theta),
                                                p_f = p_j + L_f e(theta + gamma)
    front-axle state [x_f, y_f, theta, gamma]:  p_f = [x_f, y_f],  p_j = p_f - L_f e(theta + gamma),
                                                p_r = p_j - L_r e(theta)

so ``dp/d(x, y) = I`` and ``dp/dtheta``, ``dp/dgamma`` are sums of ``L_r n(theta)`` and
``L_f n(theta + gamma)`` terms. The signed distance of each point to each rectangle is
:func:`~wl_drake.model.signed_distances_and_gradients`; the chain rule gives its gradient in the state.
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import Rectangle, VehicleParams, signed_distances_and_gradients
from wl_drake.optim.autodiff import chain, values


def _axle_points_and_derivatives(x: np.ndarray, p: VehicleParams, front: bool):
    """Points (k, 3, 2) and their derivatives wrt theta and gamma (k, 3, 2 each)."""
    x = np.asarray(x, dtype=float)
    th, ga = x[:, 2], x[:, 3]
    e_r = np.stack([np.cos(th), np.sin(th)], axis=1)
    e_f = np.stack([np.cos(th + ga), np.sin(th + ga)], axis=1)
    n_r = np.stack([-e_r[:, 1], e_r[:, 0]], axis=1) * p.L_r  # L_r n(theta)
    n_f = np.stack([-e_f[:, 1], e_f[:, 0]], axis=1) * p.L_f  # L_f n(theta + gamma)
    zero = np.zeros_like(e_r)
    if front:
        f = x[:, :2]
        joint = f - p.L_f * e_f
        pts = np.stack([joint - p.L_r * e_r, joint, f], axis=1)
        dth = np.stack([-n_r - n_f, -n_f, zero], axis=1)
        dga = np.stack([-n_f, -n_f, zero], axis=1)
    else:
        rear = x[:, :2]
        joint = rear + p.L_r * e_r
        pts = np.stack([rear, joint, joint + p.L_f * e_f], axis=1)
        dth = np.stack([zero, n_r, n_r + n_f], axis=1)
        dga = np.stack([zero, zero, n_f], axis=1)
    return pts, dth, dga


def axle_positions(x: np.ndarray, p: VehicleParams, *, front: bool = False) -> np.ndarray:
    """Rear axle, joint and front axle (k, 3, 2) of float states ``x`` (k, 4) in either representation."""
    return _axle_points_and_derivatives(x, p, front)[0]


def axle_clearances(
    x: np.ndarray, p: VehicleParams, obstacles: list[Rectangle], *, front: bool = False, gradient: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed distances of rear axle, joint and front axle to every obstacle, and their state gradients.

    Args:
        x: float states (k, 4), rear-axle (``front=False``) or front-axle representation.
        obstacles: M rectangles (M >= 1).
        gradient: False skips the gradient (returned as None).

    Returns:
        ``sd`` (k, 3, M) (points in the order rear axle, joint, front axle) and ``grad`` (k, 3, M, 4),
        ``d sd / d x`` in the representation of ``x``.
    """
    pts, dth, dga = _axle_points_and_derivatives(x, p, front)
    sd, g = signed_distances_and_gradients(pts, obstacles)  # (k, 3, M), (k, 3, M, 2): d sd / d point
    if not gradient:
        return sd, None
    grad = np.concatenate(
        [
            g,
            np.sum(g * dth[:, :, None, :], axis=-1, keepdims=True),
            np.sum(g * dga[:, :, None, :], axis=-1, keepdims=True),
        ],
        axis=-1,
    )
    return sd, grad


class ClearanceChunk:
    """The planner's clearance constraint (eq. 4) on k knots, a Drake constraint evaluator: signed
    distances of rear axle, joint and front axle of each knot to every obstacle, with their analytic
    Jacobian (the dynamics: :class:`~wl_drake.optim.EulerDefects`).

    Variables: x of the k knots (4 k). Output order: knot, point, obstacle.
    """

    def __init__(self, k: int, p: VehicleParams, obstacles: list[Rectangle]):
        self.k, self.p, self.obstacles = k, p, obstacles
        self.nout = 3 * len(obstacles) * k
        self.knot_of_row = np.repeat(np.arange(k), 3 * len(obstacles))
        self.sparsity = [(row, 4 * int(i) + c) for row, i in enumerate(self.knot_of_row) for c in range(4)]

    def evaluate(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """The clearances (3 M k) of float states ``x`` (4 k) and, if ``gradient``, their Jacobian (3 M k, 4 k)."""
        k, M = self.k, len(self.obstacles)
        sd, g = axle_clearances(x.reshape(k, 4), self.p, self.obstacles, gradient=gradient)
        if not gradient:
            return sd.ravel(), None
        J = np.zeros((k, 3, M, k, 4))
        idx = np.arange(k)
        J[idx, :, :, idx, :] = g  # (k, 3, M, 4): each knot's rows depend on its own state only
        return sd.ravel(), J.reshape(3 * M * k, 4 * k)

    def __call__(self, z):
        value, J = self.evaluate(values(z), z.dtype == object)
        return value if J is None else chain(z, value, J)
