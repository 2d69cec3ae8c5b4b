r"""The planner's outline constraint (issue 25): the machine's parts as rectangles kept a distance D from
the obstacle rectangles, by their vertices, with analytic gradients in the state.

A part P of the rear-axle state ``x = [x_r, y_r, theta, gamma]`` (:mod:`wl_drake.model.outline`) is a box
with half extents ``h_P``, yaw ``psi_P = theta + kappa_P gamma`` and centre
``c_P = r + alpha_P e(theta) + beta_P e(theta + gamma)`` (``r`` the rear axle, ``e(a) = [cos a, sin a]``,
``n(a) = [-sin a, cos a]``)::

    rear_frame:  alpha = (L_r - rear_overhang) / 2,  beta = 0,                               kappa = 0
    front_frame: alpha = L_r,                        beta = (L_f + front_overhang) / 2,      kappa = 1
    bucket:      alpha = L_r,                        beta = L_f + (front_overhang + reach)/2, kappa = 1

For a part P and an obstacle O the rows are (the distance between two disjoint convex polygons is
attained at a vertex of one of them, so the eight together are the exact condition sd(P, O) >= D when
they are apart, and smooth where they are active, outside)::

    sd_O(q_j(x)) >= D,  q_j = c_P + R(psi_P) s_j      (P's four corners, s_j = [+-h_x, +-h_y])
    sd_P(x)(o_j) >= D,  o_j the corners of O           (O's four corners to the moving box P)

with ``sd`` the exact point-to-rectangle signed distance (:mod:`wl_drake.model.geometry`). Gradients:

* a corner of P: ``d sd / d(x_r, y_r) = g``, ``d sd / d theta = g . (alpha n(theta) + beta n(theta + gamma)
  + perp(R s_j))``, ``d sd / d gamma = g . (beta n(theta + gamma) + kappa perp(R s_j))``, ``g`` the
  gradient of ``sd_O`` at ``q_j``, ``perp([a, b]) = [-b, a]``;
* a corner of O: with ``G`` the world gradient of ``sd_P`` at ``o_j`` (the box fixed),
  ``d sd / d c = -G`` and ``d sd / d psi = -G . perp(o_j - c_P)`` (moving the box is moving the point
  the other way), then the chain rule through ``c_P`` and ``psi_P``.

The vertex conditions alone do not exclude two long rectangles crossing like a plus sign with every
vertex outside the other: the plan is verified with the exact rule between and at its knots
(:mod:`wl_drake.planning.outline_check`).
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import Rectangle, VehicleParams, front_to_rear, signed_distances_and_gradients
from wl_drake.model.geometry import box_frame_distance
from wl_drake.model.outline import BUCKET, FRAMES, PARTS
from wl_drake.optim.autodiff import chain, values
from wl_drake.optim.clearance import axle_clearances

_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
"""The corners of a box in its own frame, counter-clockwise, as multiples of its half extents."""

ROWS_PER_PAIR = 8
"""Rows of one (part, obstacle) pair at one knot: four corners of the part, four of the obstacle."""


def part_geometry(p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``alpha`` (3,), ``beta`` (3,), ``kappa`` (3,) and half extents (3, 2) (m) of the parts (module
    docstring), in the order of :data:`~wl_drake.model.outline.PARTS`."""
    alpha = np.array([0.5 * (p.L_r - p.rear_overhang), p.L_r, p.L_r])
    beta = np.array([0.0, 0.5 * (p.L_f + p.front_overhang), p.L_f + 0.5 * (p.front_overhang + p.bucket_reach)])
    kappa = np.array([0.0, 1.0, 1.0])
    half = 0.5 * np.array(
        [
            [p.L_r + p.rear_overhang, p.width],
            [p.L_f + p.front_overhang, p.width],
            [p.bucket_reach - p.front_overhang, p.bucket_width],
        ]
    )
    return alpha, beta, kappa, half


def constrained_pairs(obstacles: list[Rectangle]) -> list[tuple[int, int]]:
    """(part, obstacle) index pairs the planner keeps apart: both frames from every obstacle, the bucket
    from the obstacles it may not enter."""
    return [(part, m) for m in range(len(obstacles)) for part in range(len(FRAMES))] + [
        (BUCKET, m) for m, o in enumerate(obstacles) if not o.bucket_may_enter
    ]


def _perp(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def outline_rows(
    x: np.ndarray, p: VehicleParams, obstacles: list[Rectangle], pairs: list[tuple[int, int]], gradient: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """The rows of the module docstring for states ``x`` (k, 4): values (k, len(pairs), 8) (m) (per pair
    the part's corners, then the obstacle's) and, if ``gradient``, their state gradients (k, len(pairs), 8, 4)."""
    x = np.asarray(x, dtype=float)
    alpha, beta, kappa, half = part_geometry(p)
    th, ga = x[:, 2], x[:, 3]
    e_r = np.stack([np.cos(th), np.sin(th)], axis=-1)  # (k, 2)
    e_f = np.stack([np.cos(th + ga), np.sin(th + ga)], axis=-1)
    n_r, n_f = _perp(e_r), _perp(e_f)
    c = x[:, None, :2] + alpha[None, :, None] * e_r[:, None] + beta[None, :, None] * e_f[:, None]  # (k, 3, 2)
    dc_dth = alpha[None, :, None] * n_r[:, None] + beta[None, :, None] * n_f[:, None]
    dc_dga = beta[None, :, None] * n_f[:, None]
    psi = th[:, None] + kappa[None, :] * ga[:, None]  # (k, 3)
    cs, sn = np.cos(psi)[..., None], np.sin(psi)[..., None]  # (k, 3, 1)
    s = _SIGNS[None] * half[:, None, :]  # (3, 4, 2)
    rot = np.stack([cs * s[None, ..., 0] - sn * s[None, ..., 1], sn * s[None, ..., 0] + cs * s[None, ..., 1]], -1)
    corners = c[:, :, None, :] + rot  # (k, 3, 4, 2)
    part_idx = np.array([a for a, _ in pairs], dtype=int)
    obs_idx = np.array([b for _, b in pairs], dtype=int)

    # A: the part's corners to the obstacle.
    sd_a, g_a = signed_distances_and_gradients(corners, obstacles)  # (k, 3, 4, M), (k, 3, 4, M, 2)
    sd_a = sd_a[:, part_idx, :, obs_idx].transpose(1, 0, 2)  # (k, P, 4)
    # B: the obstacle's corners to the part.
    o = np.stack([r.corners() for r in obstacles])[obs_idx]  # (P, 4, 2)
    rel = o[None] - c[:, part_idx, None, :]  # (k, P, 4, 2)
    cp, sp = cs[:, part_idx], sn[:, part_idx]  # (k, P, 1)
    local = np.stack([cp * rel[..., 0] + sp * rel[..., 1], -sp * rel[..., 0] + cp * rel[..., 1]], -1)
    hp = half[part_idx][None, :, None, :]
    sd_b, gx, gy = box_frame_distance(local[..., 0], local[..., 1], hp[..., 0], hp[..., 1])
    g_local = np.stack([gx, gy], axis=-1)
    value = np.concatenate([sd_a, sd_b], axis=2)  # (k, P, 8)
    if not gradient:
        return value, None

    g_a = g_a[:, part_idx, :, obs_idx].transpose(1, 0, 2, 3)  # (k, P, 4, 2)
    kp = kappa[part_idx][None, :, None]
    perp_rot = _perp(rot[:, part_idx])  # (k, P, 4, 2)
    dq_dth = dc_dth[:, part_idx, None, :] + perp_rot
    dq_dga = dc_dga[:, part_idx, None, :] + kp[..., None] * perp_rot
    grad_a = np.concatenate(
        [g_a, np.sum(g_a * dq_dth, -1, keepdims=True), np.sum(g_a * dq_dga, -1, keepdims=True)], axis=-1
    )
    G = np.stack([cp * g_local[..., 0] - sp * g_local[..., 1], sp * g_local[..., 0] + cp * g_local[..., 1]], -1)
    d_psi = -np.sum(G * _perp(rel), -1)  # (k, P, 4)
    d_th = -np.sum(G * dc_dth[:, part_idx, None, :], -1) + d_psi
    d_ga = -np.sum(G * dc_dga[:, part_idx, None, :], -1) + kp * d_psi
    grad_b = np.concatenate([-G, d_th[..., None], d_ga[..., None]], axis=-1)
    return value, np.concatenate([grad_a, grad_b], axis=2)


class OutlineChunk:
    """The outline rows (module docstring) of k knots, a Drake constraint evaluator with its analytic
    Jacobian and gradient sparsity (as :class:`~wl_drake.optim.ClearanceChunk` for the axle points).

    Variables: x of the k knots (4 k). Output order: knot, pair (:func:`constrained_pairs`), row; with
    ``keep`` (a boolean mask (k, pairs, 8)) only the rows it keeps, in that order.
    """

    def __init__(
        self,
        k: int,
        p: VehicleParams,
        obstacles: list[Rectangle],
        pairs: list[tuple[int, int]] | None = None,
        keep: np.ndarray | None = None,
    ):
        self.k, self.p, self.obstacles = k, p, obstacles
        self.pairs = constrained_pairs(obstacles) if pairs is None else list(pairs)
        shape = (k, len(self.pairs), ROWS_PER_PAIR)
        self.keep = np.ones(shape, bool) if keep is None else np.asarray(keep, bool).reshape(shape)
        self.knot_of_row = np.nonzero(self.keep)[0]
        self.nout = len(self.knot_of_row)
        self.sparsity = [(row, 4 * int(i) + c) for row, i in enumerate(self.knot_of_row) for c in range(4)]

    def evaluate(self, x: np.ndarray, gradient: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """The rows (nout) of float states ``x`` (4 k) and, if ``gradient``, their Jacobian (nout, 4 k)."""
        k = self.k
        value, g = outline_rows(x.reshape(k, 4), self.p, self.obstacles, self.pairs, gradient)
        if g is None:
            return value[self.keep], None
        J = np.zeros((self.nout, k, 4))
        J[np.arange(self.nout), self.knot_of_row, :] = g[self.keep]
        return value[self.keep], J.reshape(self.nout, 4 * k)

    def __call__(self, z):
        value, J = self.evaluate(values(z), z.dtype == object)
        return value if J is None else chain(z, value, J)


def machine_clearances(
    x: np.ndarray,
    p: VehicleParams,
    obstacles: list[Rectangle],
    model: str,
    *,
    front: bool = False,
    gradient: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The trackers' clearance rows of float states ``x`` (k, 4) in either representation (``front``):
    values (k, R) (m) and, if ``gradient``, their gradients (k, R, 4) in that representation.

    ``model`` 'points': the signed distances of rear axle, joint and front axle to every obstacle
    (:func:`~wl_drake.optim.clearance.axle_clearances`, R = 3 M); 'outline': the rows of the module
    docstring for :func:`constrained_pairs` (R = 8 per pair: the frames from every obstacle, the bucket
    from those it may not enter). In the front-axle representation ``r = f - L_r e(theta) - L_f e(theta +
    gamma)``, so a row's gradient gains ``g_r . (-L_r n(theta) - L_f n(theta + gamma))`` in theta and
    ``g_r . (-L_f n(theta + gamma))`` in gamma, ``g_r`` its gradient in the rear axle's position."""
    x = np.asarray(x, dtype=float)
    if model == "points":
        sd, grad = axle_clearances(x, p, obstacles, front=front, gradient=gradient)
        k = len(x)
        return sd.reshape(k, -1), None if grad is None else grad.reshape(k, -1, 4)
    if model != "outline":
        raise ValueError(f"model: must be 'points' or 'outline', got {model!r}")
    rear = front_to_rear(x.T, p).T if front else x
    value, g = outline_rows(rear, p, obstacles, constrained_pairs(obstacles), gradient)
    k = len(x)
    value = value.reshape(k, -1)
    if g is None:
        return value, None
    g = g.reshape(k, -1, 4).copy()
    if front:
        th, ga = x[:, 2], x[:, 3]
        n_r = np.stack([-np.sin(th), np.cos(th)], axis=-1)
        n_f = np.stack([-np.sin(th + ga), np.cos(th + ga)], axis=-1)
        g_xy = g[..., :2]
        g[..., 2] += np.einsum("krc,kc->kr", g_xy, -p.L_r * n_r - p.L_f * n_f)
        g[..., 3] += np.einsum("krc,kc->kr", g_xy, -p.L_f * n_f)
    return value, g


__all__ = [
    "PARTS",
    "OutlineChunk",
    "ROWS_PER_PAIR",
    "constrained_pairs",
    "machine_clearances",
    "outline_rows",
    "part_geometry",
]
