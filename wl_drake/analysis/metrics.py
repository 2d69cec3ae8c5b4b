"""Metrics of a closed-loop run (paper Table 3, Fig. 5-6).

Tracking error at each logged instant = distance from the (true) rear-axle position to
the nearest point of the polyline through the planned rear-axle knots of the current
half (by the clock, as in the paper's Fig. 5); the same for the front axle. Pose
errors at the end of each half (t = N Ts, 2 N Ts): position distance to the target,
heading and articulation errors.
"""

from __future__ import annotations

import numpy as np

from wl_drake.model import axle_points, footprint_clearance, wrap_angle
from wl_drake.planning import Plan, cusp_count, point_clearances

DIVERGENCE_M = 2.0
"""A run whose tracking error exceeds this (m) counts as diverged."""


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point (K, 2) to the polyline (M, 2)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    ap = points[:, None, :] - a[None]
    t = np.clip(np.sum(ap * ab[None], axis=-1) / L2, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - nearest, axis=-1), axis=1)


def tracking_errors(t: np.ndarray, x: np.ndarray, plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """Rear- and front-axle tracking errors (m) at each logged time."""
    p = plan.vehicle_params()
    rear, _, front = axle_points(x, p)
    e_r = np.empty(len(t))
    e_f = np.empty(len(t))
    half_of = np.where(t < plan.half_duration - 1e-9, 0, 1)
    for h in (0, 1):
        m = half_of == h
        if not np.any(m):
            continue
        kx = plan.halves[h].x
        kr, _, kf = axle_points(kx, p)
        e_r[m] = polyline_distance(rear[m], kr)
        e_f[m] = polyline_distance(front[m], kf)
    return e_r, e_f


def _pose_error(t, x, t_target, goal) -> dict:
    i = int(np.argmin(np.abs(t - t_target)))
    d = x[i] - np.asarray(goal)
    return {
        "t_s": float(t[i]),
        "position_m": float(np.hypot(d[0], d[1])),
        "heading_rad": float(abs(wrap_angle(d[2]))),
        "articulation_rad": float(abs(d[3])),
    }


def compute_metrics(result, plan: Plan, scenario) -> dict:
    """The metrics dict of ``metrics.json`` (without the manifest)."""
    p = plan.vehicle_params()
    e_r, e_f = tracking_errors(result.t, result.x, plan)
    rects = scenario.rectangles()
    clear = point_clearances(result.x, p, rects)
    stride = max(1, len(result.x) // 400)  # the footprint check is polygon geometry: subsample
    foot = min((footprint_clearance(xi, p, rects) for xi in result.x[::stride]), default=float("inf"))
    times = result.step_times
    real_fail = (~result.step_success) & (~result.step_injected)
    statuses: dict[str, int] = {}
    for ok, inj, st in zip(result.step_success, result.step_injected, result.step_status):
        if not ok and not inj:
            statuses[st] = statuses.get(st, 0) + 1
    finite = bool(np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.u_cmd)))
    collisions = int(np.count_nonzero(np.any(clear <= 0.0, axis=1))) if rects else 0
    max_err = float(np.max(e_r)) if finite else float("inf")
    return {
        "mean_abs_tracking_error_m": float(np.mean(e_r)) if finite else float("inf"),
        "max_tracking_error_m": max_err,
        "mean_abs_tracking_error_front_m": float(np.mean(e_f)) if finite else float("inf"),
        "max_tracking_error_front_m": float(np.max(e_f)) if finite else float("inf"),
        "pose_error_at_unloading": _pose_error(result.t, result.x, plan.half_duration, scenario.unloading_pose),
        "pose_error_at_loading": _pose_error(result.t, result.x, 2 * plan.half_duration, scenario.loading_pose),
        "solve_time_s": {
            "median": float(np.median(times)) if len(times) else 0.0,
            "p5": float(np.percentile(times, 5)) if len(times) else 0.0,
            "p95": float(np.percentile(times, 95)) if len(times) else 0.0,
            "max": float(np.max(times)) if len(times) else 0.0,
            "count": int(len(times)),
        },
        "solver_failures": int(np.count_nonzero(real_fail)),
        "solver_failure_statuses": statuses,
        "injected_failures": int(np.count_nonzero(result.step_injected)),
        "sensor_dropouts": int(getattr(result, "sensor_dropouts", 0)),
        "speed_sign_changes": cusp_count(result.step_u[:, 0]),
        "min_clearance_m": float(clear.min()) if rects else float("inf"),
        "min_footprint_clearance_m": float(foot),
        "collisions": collisions,
        "finite": finite,
        "diverged": bool(not finite or max_err > DIVERGENCE_M),
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
    }
