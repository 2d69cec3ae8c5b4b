r"""The clearance rows of the LPV/LTI tracking QP (issue 13) and their presolve.

For each step i = 1..N, axle point j (rear axle, joint, front axle:
:func:`~wl_drake.optim.clearance.axle_clearances`, shared with the planner) and obstacle m, the
signed distance linearised about the nominal state x*_i of step i, in the representation of the QP
(rear- or front-axle), stays above ``MpcSettings.obstacle_margin``::

    sd_jm(x*_i) + grad sd_jm(x*_i) . x_e(i) >= margin - c_i,   c_i >= 0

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

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim.clearance import axle_clearances, axle_positions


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


def _obstacles_within_reach(
    E: np.ndarray,
    x_nom: np.ndarray,
    front: bool,
    obstacles: list[Rectangle],
    p: VehicleParams,
    margin: float,
    u_abs: np.ndarray,
) -> list[Rectangle]:
    """The obstacles that some row may come within the margin of: a cheap, conservative pre-pass of
    the exact presolve (which needs the signed distances and gradients).

    ``|p - c| - |h|`` (the distance to the circumscribed circle) bounds the signed distance from
    below; ``|grad . x_e(i)| <= w . |x_e(i)|`` with ``w = [1, 1, L_r + L_f, L_f]`` (the gradient in
    the point is a unit vector; the lever arms of theta and gamma are at most L_r + L_f and L_f),
    and ``|x_e(i)| <= |Phi_i x_e(0)| + |Gamma_i| u_abs``, ``u_abs`` bounding |U| entrywise.
    """
    w = np.array([1.0, 1.0, p.L_r + p.L_f, p.L_f])
    Ei = E[1:, :4, :]
    reach = (np.abs(Ei[..., 0]) + np.abs(Ei[..., 1:]) @ u_abs) @ w  # (N,)
    pts = axle_positions(x_nom[1:], p, front=front)  # (N, 3, 2)
    return [
        r
        for r in obstacles
        if np.any(
            np.linalg.norm(pts - np.asarray(r.center, float), axis=-1)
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
) -> tuple[np.ndarray, np.ndarray] | None:
    """The rows kept by the presolve, ``(C, lower)`` with ``C z >= lower`` over the variables
    z = [U (2N), s (N, articulation slacks), c (N, clearance slacks)]; None when none can be active.

    Args:
        E: the stacked predictions ``[Phi x_e(0) | Gamma]`` (N+1, n, 1 + 2N) of
            :class:`~wl_drake.control.condenser.Condenser` (n = 4, or 5 with the speed lag).
        x_nom: nominal states (N+1, 4) in the QP's representation (``front``).
        u_lo, u_hi: bounds on U (:func:`input_reach`).
        presolve: False keeps every row (to test that the presolve is exact).

    The linearised distance of row (i, j, m) is ``d(U) = sd + grad . E_i[:, 0] + (grad . E_i[:, 1:]) U``;
    it is kept when ``min d(U)`` over ``u_lo <= U <= u_hi`` is below the margin.
    """
    N = len(x_nom) - 1
    if presolve:
        obstacles = _obstacles_within_reach(E, x_nom, front, obstacles, p, margin, np.maximum(-u_lo, u_hi))
        if not obstacles:
            return None
    sd, grad = axle_clearances(x_nom[1:], p, obstacles, front=front)
    C = grad.reshape(N, -1, 4) @ E[1:, :4, :]  # (N, 3 M, 1 + 2N)
    d0 = sd.reshape(N, -1) + C[..., 0]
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
