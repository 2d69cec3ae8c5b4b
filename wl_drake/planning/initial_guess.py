"""Geometric reverse-then-forward initial guess for the planning NLP.

IPOPT finds a local optimum near its starting point, and a guess that passes through
an obstacle ends in "Infeasible_Problem_Detected". The guess is a Y-shaped path: a
reverse leg from the start pose to a turning pose T, then a forward leg from T to the
goal pose, each a cubic Hermite curve of the rear axle with tangents along the
headings. T is chosen from a grid of candidates by a score of

    length + w_curv * sum(max(|kappa| - kappa_max, 0)) ds + w_clear * sum(max(D + margin - clearance, 0)) ds

over the rear axle, joint and front axle (kappa_max is the curvature at gamma_max).
The states follow from the path: theta from its tangent (plus pi on the reverse leg),
gamma from its curvature (:func:`wl_drake.model.articulation_for_curvature`), time
along each leg from a smooth speed profile that is at rest at the ends and the cusp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wl_drake.model import Rectangle, VehicleParams, articulation_for_curvature, axle_points, signed_distance


@dataclass
class GuessConfig:
    """Search grid and weights of the initial guess."""

    back_distances: tuple[float, ...] = (3.0, 4.5, 6.0, 7.5, 9.0, 11.0, 13.0)
    """Candidate distances of the turning point behind the start pose (m)."""
    back_angles_deg: tuple[float, ...] = tuple(range(-75, 76, 15))
    """Candidate directions of the turning point relative to straight back (deg)."""
    turn_headings_deg: tuple[float, ...] = tuple(range(-120, 121, 15))
    """Candidate headings at the turning point relative to the start heading (deg)."""
    curvature_weight: float = 200.0
    """Weight of curvature beyond the articulation limit (m per (1/m) m)."""
    clearance_weight: float = 500.0
    """Weight of clearance below safety distance + margin (1 per m of path)."""
    clearance_margin: float = 0.5
    """Extra clearance the guess aims for beyond the safety distance (m)."""
    samples_per_leg: int = 60


def _hermite(p0, t0, p1, t1, s):
    """Cubic Hermite points (len(s), 2) and first/second derivatives wrt s in [0, 1]."""
    s = s[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    pts = h00 * p0 + h10 * t0 + h01 * p1 + h11 * t1
    d1 = d00 * p0 + d10 * t0 + d01 * p1 + d11 * t1
    d2 = e00 * p0 + e10 * t0 + e01 * p1 + e11 * t1
    return pts, d1, d2


def _leg(p0, heading0, p1, heading1, reverse: bool, n: int):
    """A leg of the rear-axle path; motion direction is -heading when reversing."""
    sgn = -1.0 if reverse else 1.0
    chord = max(np.linalg.norm(p1 - p0), 1e-3)
    m0 = sgn * np.array([np.cos(heading0), np.sin(heading0)]) * chord
    m1 = sgn * np.array([np.cos(heading1), np.sin(heading1)]) * chord
    s = np.linspace(0.0, 1.0, n)
    pts, d1, d2 = _hermite(p0, m0, p1, m1, s)
    speed = np.maximum(np.linalg.norm(d1, axis=1), 1e-9)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    ds = speed / (n - 1)
    motion_heading = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
    return pts, kappa, ds, motion_heading


def _score(legs, p: VehicleParams, obstacles, safety, cfg: GuessConfig) -> float:
    kappa_max = 1.0 / p.min_turning_radius()
    total = 0.0
    for pts, kappa, ds, heading, reverse in legs:
        total += ds.sum()
        total += cfg.curvature_weight * np.sum(np.maximum(np.abs(kappa) - kappa_max, 0.0) * ds)
        if obstacles:
            theta = heading + (np.pi if reverse else 0.0)
            gamma = np.clip(
                articulation_for_curvature(kappa * (-1.0 if reverse else 1.0), p), -p.gamma_max, p.gamma_max
            )
            x = np.column_stack([pts, theta, gamma])
            axle = np.stack(axle_points(x, p), axis=1)
            clear = np.min(np.stack([signed_distance(axle, r) for r in obstacles]), axis=0).min(axis=1)
            total += cfg.clearance_weight * np.sum(np.maximum(safety + cfg.clearance_margin - clear, 0.0) * ds)
    return float(total)


def _profile(n_knots: int) -> np.ndarray:
    """Fraction of the leg length travelled at n_knots equally spaced times, at rest at both ends."""
    tau = np.linspace(0.0, 1.0, n_knots)
    return tau - np.sin(2 * np.pi * tau) / (2 * np.pi)


def initial_guess(
    start: np.ndarray,
    goal: np.ndarray,
    N: int,
    Ts: float,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg: GuessConfig | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Knot states (N+1, 4) and inputs (N+1, 2) of a reverse-then-forward path.

    Also returns a dict with the turning pose, the path length and the score.
    """
    cfg = cfg or GuessConfig()
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    p0, th0 = start[:2], start[2]
    pg, thg = goal[:2], goal[2]
    n = cfg.samples_per_leg
    best = None
    for dist in cfg.back_distances:
        for ang in np.radians(cfg.back_angles_deg):
            pT = p0 - dist * np.array([np.cos(th0 + ang), np.sin(th0 + ang)])
            for dth in np.radians(cfg.turn_headings_deg):
                thT = th0 + dth
                legs = [(*_leg(p0, th0, pT, thT, True, n), True), (*_leg(pT, thT, pg, thg, False, n), False)]
                sc = _score(legs, p, obstacles, safety_distance, cfg)
                if best is None or sc < best[0]:
                    best = (sc, pT, thT, legs)
    score, pT, thT, legs = best
    lengths = [leg[2].sum() for leg in legs]
    # Split the knots between the legs by length; each leg starts and ends at rest.
    n1 = int(np.clip(round(N * lengths[0] / sum(lengths)), 2, N - 2))
    counts = [n1, N - n1]
    xs, vs = [], []
    for (pts, kappa, ds, heading, reverse), m in zip(legs, counts):
        s_cum = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]))])
        frac = _profile(m + 1) * s_cum[-1]
        theta = heading + (np.pi if reverse else 0.0)
        gamma = np.clip(articulation_for_curvature(kappa * (-1.0 if reverse else 1.0), p), -p.gamma_max, p.gamma_max)
        x = np.column_stack(
            [
                np.interp(frac, s_cum, pts[:, 0]),
                np.interp(frac, s_cum, pts[:, 1]),
                np.interp(frac, s_cum, theta),
                np.interp(frac, s_cum, gamma),
            ]
        )
        speed = np.diff(frac) / Ts * (-1.0 if reverse else 1.0)
        xs.append(x)
        vs.append(speed)
    x = np.vstack([xs[0], xs[1][1:]])
    # Keep theta continuous with the start heading and land on the goal's branch.
    x[:, 2] = np.unwrap(x[:, 2])
    x[:, 2] += th0 - x[0, 2]
    x[0], x[-1] = start, goal
    x[:, 3] = np.clip(x[:, 3], -p.gamma_max, p.gamma_max)
    v = np.concatenate([vs[0], vs[1], [0.0]])
    gdot = np.concatenate([np.diff(x[:, 3]) / Ts, [0.0]])
    u = np.column_stack([np.clip(v, -p.v_max, p.v_max), np.clip(gdot, -p.gdot_max, p.gdot_max)])
    u[0] = 0.0
    u[-1] = 0.0
    info = {
        "turning_pose": [float(pT[0]), float(pT[1]), float(thT)],
        "path_length_m": float(sum(lengths)),
        "score": score,
    }
    return x, u, info
