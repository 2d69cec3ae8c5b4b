"""Metrics of a closed-loop run (paper Table 3, Fig. 5-6).

Tracking error at each logged instant = distance from the (true) rear-axle position to
the nearest point of the polyline through the planned rear-axle knots of the current
half (by the clock, as in the paper's Fig. 5); the same for the front axle. Pose
errors at the end of each half (t = N Ts, 2 N Ts): position distance to the target,
heading and articulation errors. After a safe stop the machine no longer tracks: the
errors are taken up to the stop.

Ride metrics (how a 20 t machine is driven; :func:`ride_metrics`):

* speed-command variation: the total variation of the applied (held) speed command over the
  cycle, its steps from and to zero at the ends included, over that of the plan's speeds v*;
* sign changes of the applied speed command and direction changes of the true speed, each
  ignoring values within the dead band :data:`~wl_drake.planning.MOVING_SPEED` (a change of
  direction is a shuttle shift), beside the plan's own count (its cusps and the turn between
  the halves);
* the share of the cycle with the applied articulation-rate command at the bound
  (|gdot| >= 0.99 gdot_max);
* the RMS longitudinal jerk of the true speed (second difference at the log rate, no filter)
  and the largest true speed above the plan's.

Clearance, by the machine's outline (:func:`~wl_drake.model.assess_outline`, the one collision rule) at
every logged sample: ``min_frame_clearance_m`` (either frame to any obstacle; negative: inside),
``bucket_penetration_m`` (the bucket's deepest reach into each obstacle, by name) and ``collisions`` (the
samples with a frame inside an obstacle, or the bucket inside one it may not enter), ``end_clearance_m`` (the
parts kept out, both frames and the bucket from the obstacles it may not enter, at the last logged
sample: where the machine rests, at the loading pose or where the supervisor stopped it). ``min_clearance_m``
is the paper's point model beside it: the rear axle, joint and front axle (the points of eq. 4).

A run has one status, in this precedence: ``collided`` (a logged sample in collision by the outline),
``diverged`` (tracking error above :data:`DIVERGENCE_M`, or non-finite),
``safe_stopped`` (the supervisor stopped it), ``completed``.
"""

from __future__ import annotations

import numpy as np

from wl_drake.control import SafeStop, locate
from wl_drake.model import assess_outline, axle_points, kept_clearances, wrap_angle
from wl_drake.planning import MOVING_SPEED, Plan, cusp_count, point_clearances

DIVERGENCE_M = 2.0
"""A run whose tracking error exceeds this (m) counts as diverged."""
_NOT_FINITE = "the run's state or command became non-finite (diverged)"
_NO_OBSTACLES = "the site has no obstacles"
NULL_REASONS = {
    "mean_abs_tracking_error_m": _NOT_FINITE,
    "max_tracking_error_m": _NOT_FINITE,
    "mean_abs_tracking_error_front_m": _NOT_FINITE,
    "max_tracking_error_front_m": _NOT_FINITE,
    "min_clearance_m": _NO_OBSTACLES,
    "min_frame_clearance_m": _NO_OBSTACLES,
    "end_clearance_m": _NO_OBSTACLES,
    "speed_command_variation_ratio": "the plan's speeds do not vary (a ratio to zero)",
}
"""Why a metric is undefined (infinite in Python, null in metrics.json, beside the reason)."""


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point (K, 2) to the polyline (M, 2)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    ap = points[:, None, :] - a[None]
    t = np.clip(np.sum(ap * ab[None], axis=-1) / L2, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - nearest, axis=-1), axis=1)


def tracking_errors(t: np.ndarray, x: np.ndarray, plan: Plan, revisions=None) -> tuple[np.ndarray, np.ndarray]:
    """Rear- and front-axle tracking errors (m) at each logged time, against the plan in force:
    ``revisions`` [(time put in force, Plan), ...] (the initial plan first) when the run replanned."""
    p = plan.vehicle_params()
    rear, _, front = axle_points(x, p)
    e_r = np.empty(len(t))
    e_f = np.empty(len(t))
    revisions = revisions or [(-np.inf, plan)]
    starts = [r[0] for r in revisions] + [np.inf]
    for (t0, in_force), t1 in zip(revisions, starts[1:]):
        during = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
        half_of = np.where(t < in_force.half_end(0) - 1e-9, 0, 1)  # a replan may have lengthened half 0
        for h in (0, 1):
            m = during & (half_of == h)
            if not np.any(m):
                continue
            kr, _, kf = axle_points(in_force.halves[h].x, p)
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


RATE_LIMIT_FRACTION = 0.99
"""An articulation-rate command counts as at its bound from this fraction of gdot_max on."""
STATUSES = ("collided", "diverged", "safe_stopped", "completed")
"""A run's status, in precedence order."""


def plan_speeds(plan: Plan, t: np.ndarray) -> np.ndarray:
    """The plan's held speed v* at each time ``t`` (0 past the end of each half)."""
    out = np.zeros(len(t))
    for i, ti in enumerate(t):
        half, k = locate(plan, float(ti))
        if k < plan.halves[half].N:
            out[i] = plan.halves[half].u[k, 0]
    return out


def ride_metrics(result, plan: Plan) -> dict:
    """The ride metrics of the module docstring (how the machine was driven)."""
    p = plan.vehicle_params()
    v_plan = np.concatenate([h.u[:, 0] for h in plan.halves])
    v_cmd = np.asarray(result.u_cmd[:, 0], float)
    tv_plan = float(np.abs(np.diff(np.concatenate([[0.0], v_plan, [0.0]]))).sum())
    tv_cmd = float(np.abs(np.diff(np.concatenate([[0.0], v_cmd, [0.0]]))).sum())
    speed = np.asarray(result.speed, float)
    dt = float(np.median(np.diff(result.t))) if len(result.t) > 1 else 1.0
    jerk = np.diff(speed, 2) / dt**2 if len(speed) > 2 else np.zeros(1)
    at_bound = np.abs(result.u_cmd[:, 1]) >= RATE_LIMIT_FRACTION * p.gdot_max
    overspeed = np.abs(speed) - np.abs(plan_speeds(plan, result.t))
    return {
        "speed_command_variation": tv_cmd,
        "speed_command_variation_ratio": tv_cmd / tv_plan if tv_plan > 0 else float("inf"),
        "speed_sign_changes": cusp_count(v_cmd, MOVING_SPEED),
        "direction_changes": cusp_count(speed, MOVING_SPEED),
        "plan_direction_changes": cusp_count(v_plan, MOVING_SPEED),
        "articulation_rate_limit_share": float(np.mean(at_bound)) if len(at_bound) else 0.0,
        "rms_jerk_m_s3": float(np.sqrt(np.mean(jerk**2))),
        "max_overspeed_m_s": float(max(overspeed.max(), 0.0)) if len(overspeed) else 0.0,
    }


def penetration_text(penetration: dict[str, float]) -> str:
    """The bucket's penetration per obstacle as one CSV cell: ``pile=1.1;truck=0.998`` (m, the shortest repr
    of each float, so that it reads back exactly), empty without obstacles."""
    return ";".join(f"{name}={depth!r}" for name, depth in penetration.items())


def run_status(collisions: int, diverged: bool, safe_stopped: bool) -> str:
    """The one status of a run, in the precedence of :data:`STATUSES`."""
    if collisions:
        return "collided"
    if diverged:
        return "diverged"
    return "safe_stopped" if safe_stopped else "completed"


def compute_metrics(result, plan: Plan, scenario) -> dict:
    """The metrics dict of ``metrics.json`` (without the manifest)."""
    p = plan.vehicle_params()
    stopped = bool(getattr(result, "safe_stop_reason", ""))
    # The errors of the tracking, which ends at a safe stop.
    tracked = result.t <= result.safe_stop_t + 1e-9 if stopped else np.ones(len(result.t), dtype=bool)
    e_r, e_f = tracking_errors(result.t[tracked], result.x[tracked], plan, getattr(result, "plan_revisions", None))
    rects = scenario.rectangles()
    clear = point_clearances(result.x, p, rects)
    outline = assess_outline(result.x, p, rects)
    times = result.step_times
    real_fail = (~result.step_success) & (~result.step_injected)
    statuses: dict[str, int] = {}
    for ok, inj, st in zip(result.step_success, result.step_injected, result.step_status):
        if not ok and not inj:
            statuses[st] = statuses.get(st, 0) + 1
    finite = bool(np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.u_cmd)))
    collisions = int(np.count_nonzero(outline.collided_samples))
    max_err = float(np.max(e_r)) if finite else float("inf")
    diverged = bool(not finite or max_err > DIVERGENCE_M)
    stops = getattr(result, "safe_stops", None) or []
    if stopped and not stops:  # a result saved before stops were logged
        stops = [
            SafeStop(
                float(result.safe_stop_t),
                tuple(result.safe_stop_pose),
                float(result.safe_stop_clearance_m),
                result.safe_stop_reason,
            )
        ]
    safe_stops = [
        {
            "t_s": float(s.t),
            "pose": [float(a) for a in s.pose],
            "predicted_clearance_m": float(s.predicted_clearance_m),
            "reason": s.reason,
        }
        for s in stops
    ]
    replans = getattr(result, "replans", None) or []
    final = (getattr(result, "plan_revisions", None) or [(0.0, plan)])[-1][1]  # its halves' ends: where it stops
    return {
        "status": run_status(collisions, diverged, stopped),
        "mean_abs_tracking_error_m": float(np.mean(e_r)) if finite else float("inf"),
        "max_tracking_error_m": max_err,
        "mean_abs_tracking_error_front_m": float(np.mean(e_f)) if finite else float("inf"),
        "max_tracking_error_front_m": float(np.max(e_f)) if finite else float("inf"),
        "pose_error_at_unloading": _pose_error(result.t, result.x, final.half_end(0), scenario.unloading_pose),
        "pose_error_at_loading": _pose_error(result.t, result.x, final.end_time, scenario.loading_pose),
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
        **ride_metrics(result, plan),
        "min_clearance_m": float(clear.min()) if rects else float("inf"),
        "min_frame_clearance_m": outline.min_frame_clearance,
        "end_clearance_m": float(kept_clearances(result.x[-1:], p, rects).min()) if rects else float("inf"),
        "bucket_penetration_m": outline.bucket_penetration,
        "collisions": collisions,
        "finite": finite,
        "diverged": diverged,
        "safe_stops": safe_stops,
        "safe_stop_count": len(safe_stops),
        "replans": [
            {
                "t_s": r.t,
                "t_swap_s": r.t_swap,
                "reason": r.reason,
                "success": r.success,
                "wall_time_s": r.wall_time_s,
                "iterations": r.iterations,
                "half": r.half,
                "knot": r.knot,
                "status": r.status,
            }
            for r in replans
        ],
        "replan_count": sum(1 for r in replans if r.success),
        "replan_failures": sum(1 for r in replans if not r.success),
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
    }
