r"""The clearance rows of the LPV/LTI tracking QP (issue 13) and their presolve.

For each step i = 1..N and row j of ``MpcSettings.obstacle_rows_model``
(:func:`~wl_drake.optim.machine_clearances`, shared with the planner: 'points', each axle point (rear
axle, joint, front axle) to each obstacle; 'outline', the corners of each frame (and of the bucket, where
it may not enter) to each obstacle and the obstacle's corners to each part), the signed distance
linearised about the nominal state x*_i of step i, in the representation of the QP (rear- or front-axle),
stays above the model's margin (``MpcSettings.rows_margin``)::

    sd_j(x*_i) + grad sd_j(x*_i) . x_e(i) >= margin - c_i,   c_i >= 0

The rows of one step share one slack c_i, penalised like the articulation slacks
(``obstacle_slack_linear`` sum(c) + ``obstacle_slack_quadratic`` ||c||^2). With the condensed
prediction ``x_e(i) = Phi_i x_e(0) + Gamma_i U`` a row reads
``(grad Gamma_i) U + c_i >= margin - sd - grad Phi_i x_e(0)``.

Presolve (exact): a row whose linearised distance stays at or above the margin for every U in the
hard input box (and, 'physical', the rate reach) holds with c_i = 0 whatever U is, so it cannot be
active and is dropped; a cheap conservative pre-pass skips the obstacles out of reach altogether.
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import Rectangle, VehicleParams, front_to_rear
from wl_drake.model.outline import part_boxes
from wl_drake.optim import machine_clearances
from wl_drake.optim.clearance import axle_positions


def input_reach(
    u_nom: np.ndarray, u_last: np.ndarray, u_max: np.ndarray, rate_reach: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (2N each) on U = u - u* under the hard box |u(i)| <= u_max (``u_max`` tiled, 2N) and,
    with ``rate_reach`` (2N: (i + 1) [a_max, gddot_max] Ts), the reach u(-1) +- rate_reach."""
    lo, hi = -u_max, u_max.copy()
    if rate_reach is not None:
        ul = np.tile(np.asarray(u_last, float), len(u_max) // 2)
        lo = np.maximum(lo, ul - rate_reach)
        np.minimum(hi, ul + rate_reach, out=hi)
    un = u_nom.reshape(-1)
    return lo - un, hi - un


def _lever_arms(p: VehicleParams, model: str) -> np.ndarray:
    """``w`` of :func:`_obstacles_within_reach`: how far a row moves per unit of each state error (m per
    m, m per rad). The axle points: 1 in position, at most L_r + L_f in theta and L_f in gamma. The
    outline's corners: 1 in position, and in theta and gamma at most the machine's whole length and
    width from either axle (a corner or an obstacle's corner against a moving part)."""
    if model == "points":
        return np.array([1.0, 1.0, p.L_r + p.L_f, p.L_f])
    length = p.rear_overhang + p.L_r + p.L_f + p.bucket_reach + max(p.width, p.bucket_width)
    return np.array([1.0, 1.0, length, length])


def _obstacles_within_reach(
    E: np.ndarray,
    x_nom: np.ndarray,
    front: bool,
    obstacles: list[Rectangle],
    p: VehicleParams,
    margin: float,
    u_abs: np.ndarray,
    model: str,
) -> list[Rectangle]:
    """The obstacles that some row may come within the margin of: a cheap, conservative pre-pass of
    the exact presolve (which needs the signed distances and gradients).

    ``|c - c_O| - r - |h_O|`` (the distance between the circles circumscribing a part and the obstacle;
    for the axle points r = 0) bounds the signed distance from below; ``|grad . x_e(i)| <= w . |x_e(i)|``
    with ``w`` the rows' lever arms of ``model`` (:func:`_lever_arms`), and ``|x_e(i)| <= |Phi_i x_e(0)| + |Gamma_i|
    u_abs``, ``u_abs`` bounding |U| entrywise.
    """
    Ei = E[1:, :4, :]
    reach = (np.abs(Ei[..., 0]) + np.abs(Ei[..., 1:]) @ u_abs) @ _lever_arms(p, model)  # (N,)
    if model == "points":
        centres, radii = axle_positions(x_nom[1:], p, front=front), np.zeros(3)  # (N, 3, 2)
    else:
        rear = front_to_rear(x_nom[1:].T, p).T if front else x_nom[1:]
        centres, _, half = part_boxes(rear, p)
        radii = np.linalg.norm(half, axis=-1)
    return [
        r
        for r in obstacles
        if np.any(
            np.linalg.norm(centres - np.asarray(r.center, float), axis=-1)
            - radii
            - float(np.linalg.norm(r.half_extents))
            - reach[:, None]
            < margin
        )
    ]


def clearance_rows(
    E: np.ndarray,
    x_nom: np.ndarray,
    front: bool,
    obstacles: list[Rectangle],
    p: VehicleParams,
    margin: float,
    u_lo: np.ndarray,
    u_hi: np.ndarray,
    *,
    presolve: bool = True,
    model: str = "points",
) -> tuple[np.ndarray, np.ndarray] | None:
    """The rows kept by the presolve, ``(C, lower)`` with ``C z >= lower`` over the variables
    z = [U (2N), s (N, articulation slacks), c (N, clearance slacks)]; None when none can be active.

    Args:
        E: the stacked predictions ``[Phi x_e(0) | Gamma]`` (N+1, n, 1 + 2N) of
            :class:`~wl_drake.control.condenser.Condenser` (n = 4, or 5 with the speed lag).
        x_nom: nominal states (N+1, 4) in the QP's representation (``front``).
        u_lo, u_hi: bounds on U (:func:`input_reach`).
        presolve: False keeps every row (to test that the presolve is exact).
        model: 'points' or 'outline' (module docstring).

    The linearised distance of row (i, j, m) is ``d(U) = sd + grad . E_i[:, 0] + (grad . E_i[:, 1:]) U``;
    it is kept when ``min d(U)`` over ``u_lo <= U <= u_hi`` is below the margin.
    """
    N = len(x_nom) - 1
    if presolve:
        u_abs = np.maximum(-u_lo, u_hi)
        obstacles = _obstacles_within_reach(E, x_nom, front, obstacles, p, margin, u_abs, model)
        if not obstacles:
            return None
    sd, grad = machine_clearances(x_nom[1:], p, obstacles, model, front=front)
    C = grad @ E[1:, :4, :]  # (N, R, 1 + 2N)
    d0 = sd + C[..., 0]
    CU = C[..., 1:]
    if presolve:
        keep = d0 + np.maximum(CU, 0.0) @ u_lo + np.minimum(CU, 0.0) @ u_hi < margin
    else:
        keep = np.ones(d0.shape, bool)
    if not keep.any():
        return None
    step, _ = np.nonzero(keep)
    rows = np.zeros((len(step), 4 * N))
    rows[:, : 2 * N] = CU[keep]
    rows[np.arange(len(step)), 3 * N + step] = 1.0
    return rows, margin - d0[keep]
