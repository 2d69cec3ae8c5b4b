r"""What a shift books per cycle (``cycles.csv``) and for the whole shift (``shift.json``).

Per cycle, on the cycle's own timeline (its plan starts at ``t_start_s``):

* status (:data:`~wl_drake.analysis.metrics.STATUSES`, or ``skipped`` with its reason), cycle time,
  each half's knot count and the planning wall time;
* tracking error (mean over the cycle and per half, against the plan in force), ride metrics,
  clearance (the axle points of the paper's point model, and the frames by the machine's outline), collision
  samples (by the outline), the bucket's penetration per obstacle, safe stops, replans;
* payload moved: the bucket's load when the rear axle was within ``dump_tolerance_m`` of the
  unloading pose as half 0 ended (dumped into the truck), else 0;
* energy: positive traction work and braking work at the wheels, separately::

      W_trac = sum_k max(F_t,k v_k, 0) dt,   W_brake = sum_k (|F_b,k v_k| + max(-F_t,k v_k, 0)) dt

  from the high-fidelity plant's drive and service-brake forces at the log rate (braking is the
  service brake's work and the drivetrain's retarding, negative drive power); the kinematic plant
  has no forces and is booked by its point-mass model, F = m dv/dt with m the operating mass plus
  the payload on board (so grade, rolling resistance and slip are not in its figures).

The cycle's phases (issue 29, :class:`~wl_drake.model.work_cycle.CyclePhases`): the fill, the
driven haul (the boom lifting), a wait for the boom, the dump, the driven return (the boom
lowering), a wait for it; ``cycle_time_s`` is their sum. The lifting work ``m g dh`` of the payload
is booked beside the traction work.

The shift: cycles done (completed) / skipped / safe-stopped / collided / diverged, productivity in
cycles and tonnes per hour of the cycles' time and per working hour (``working_hour_min`` productive
minutes: the handbook's 50-minute hour, t/h x 50 / 60), the mean phase times, energy per tonne
(traction, braking, lifting), direction changes per cycle.

The driving cycle: a completed cycle's time without its fill and its dump (its haul, return, boom and
lower waits, waits for plans and a return to the pile), a cycle as shifts booked it before issue 29, so
that their cycles per hour compare (``mean_driving_cycle_s``, ``driving_cycles_per_hour`` = 3600 s over
it).
"""

from __future__ import annotations

import math

import numpy as np

from wl_drake.analysis.metrics import STATUSES, compute_metrics, penetration_text, tracking_errors
from wl_drake.store.shift_files import RUN_METRIC_COLUMNS


def energy_kj(t: np.ndarray, speed: np.ndarray, forces: np.ndarray | None, mass_kg: np.ndarray) -> tuple[float, float]:
    """(W_trac, W_brake) of the module docstring (kJ); ``forces`` (K, 2) [F_t, F_b] or None (point mass)."""
    if len(t) < 2:
        return 0.0, 0.0
    dt = np.diff(t)
    v = np.asarray(speed, float)
    if forces is not None:
        drive = forces[:-1, 0] * v[:-1]
        traction = np.maximum(drive, 0.0)
        braking = np.abs(forces[:-1, 1] * v[:-1]) + np.maximum(-drive, 0.0)  # the brake force opposes v
    else:
        # F = m dv/dt at the interval's mean speed: the work then sums to the change of m v^2 / 2 exactly
        # (at v_k it fell short by m dv^2 / 2 per interval: 4 % more braking than traction over a shift)
        power = mass_kg[:-1] * np.diff(v) / dt * 0.5 * (v[:-1] + v[1:])
        traction, braking = np.maximum(power, 0.0), np.maximum(-power, 0.0)
    return float(np.sum(traction * dt)) / 1e3, float(np.sum(braking * dt)) / 1e3


def cycle_row(
    cycle: int,
    result,
    plan,
    scenario,
    *,
    truck,
    start,
    forces,
    mass_kg,
    payload_t: float,
    dump_tolerance_m: float,
    planning,
    rss_mb: float,
) -> dict:
    """The ``cycles.csv`` row of a cycle that ran; ``planning`` its :class:`~wl_drake.planning.CyclePlan`."""
    m = compute_metrics(result, plan, scenario)
    e_r, _ = tracking_errors(result.t, result.x, plan, result.plan_revisions or None)
    final = (result.plan_revisions or [(plan.t0, plan)])[-1][1]  # a replan may have lengthened half 0
    half0 = result.t < final.half_end(0) - 1e-9
    unloading_error = m["pose_error_at_unloading"]["position_m"]
    moved = payload_t if (unloading_error <= dump_tolerance_m and not m["collisions"]) else 0.0
    w_trac, w_brake = energy_kj(result.t, result.speed, forces, mass_kg)
    return {
        "cycle": cycle,
        "status": m["status"],
        "t_start_s": plan.t0 - planning.wait_s,  # when it was due: the wait for its plan is in its time
        "cycle_time_s": plan.end_time - plan.t0 + planning.wait_s,
        "N0": plan.halves[0].N,
        "N1": plan.halves[1].N,
        "truck_x": truck.x,
        "truck_y": truck.y,
        "truck_yaw": truck.yaw,
        **{f"start_{k}": float(v) for k, v in zip(("x", "y", "theta", "gamma"), start)},
        "mean_error_m": m["mean_abs_tracking_error_m"],
        "mean_error_half0_m": float(np.mean(e_r[half0])) if np.any(half0) else math.nan,
        "mean_error_half1_m": float(np.mean(e_r[~half0])) if np.any(~half0) else math.nan,
        "max_error_m": m["max_tracking_error_m"],
        **{k: m[k] for k in RUN_METRIC_COLUMNS},
        "bucket_penetration_m": penetration_text(m["bucket_penetration_m"]),
        "safe_stops": m["safe_stop_count"],
        "replans": m["replan_count"],
        "payload_t": moved,
        "traction_work_kj": w_trac,
        "braking_work_kj": w_brake,
        "unloading_position_error_m": unloading_error,
        "skip_reason": "",
        "confirmed_unreachable": False,
        **planning_columns(planning),
        "tracking_wall_s": result.wall_time_s,
        "replan_wall_s": float(sum(r["wall_time_s"] or 0.0 for r in m["replans"])),
        "rss_mb": rss_mb,
    }


def with_recovery(row: dict, recovery, empty_mass_kg: float = math.nan) -> dict:
    """A ran cycle's ``row`` with the return to the pile after it (a
    :class:`~wl_drake.sim.shift.recovery.Recovery`, None when the cycle ended at the pile): its columns,
    and its time, collisions, stops, replans, energy (of the empty machine, ``empty_mass_kg`` for the
    point mass) and clearance in the cycle's (the cycle is over when the machine is back). A collided
    return makes the cycle ``collided``; one that ended short again (a stop on the way) leaves it
    ``safe_stopped`` at best (:data:`~wl_drake.analysis.metrics.STATUSES`)."""
    if recovery is None:
        return {**row, "recovery": "", "recovery_distance_m": 0.0, "recovery_s": 0.0}
    replans = [r for result, _ in recovery.driven for r in result.replans]
    work = [
        energy_kj(result.t, result.speed, forces, np.full(len(result.t), empty_mass_kg))
        for result, forces in recovery.driven
    ]
    row = {
        **row,
        "recovery": recovery.status,
        "recovery_distance_m": recovery.distance_m,
        "recovery_s": recovery.duration_s,
        "recovery_min_frame_clearance_m": recovery.min_frame_clearance_m,
        "recovery_reason": recovery.reason,
        "cycle_time_s": row["cycle_time_s"] + recovery.duration_s,
        "collisions": row["collisions"] + recovery.collisions,
        "safe_stops": row["safe_stops"] + recovery.safe_stops,
        "replans": row["replans"] + sum(1 for r in replans if r.success),
        "replan_failures": row["replan_failures"] + sum(1 for r in replans if not r.success),
        "traction_work_kj": row["traction_work_kj"] + sum(w for w, _ in work),
        "braking_work_kj": row["braking_work_kj"] + sum(b for _, b in work),
        "planning_wall_s": row["planning_wall_s"] + recovery.planning_wall_s,
    }
    row["min_frame_clearance_m"] = min(row["min_frame_clearance_m"], recovery.min_frame_clearance_m)
    status = "collided" if recovery.collisions else ("safe_stopped" if recovery.status == "stopped" else "completed")
    row["status"] = min(row["status"], status, key=STATUSES.index)
    return row


def skipped_row(cycle: int, t: float, truck, start, planning, rss_mb: float) -> dict:
    """The row of a cycle that did not plan: its reason, whether unreachability is confirmed."""
    return {
        "cycle": cycle,
        "status": "skipped",
        "t_start_s": t,
        "cycle_time_s": planning.wait_s,  # the machine stood while the planner tried
        "truck_x": truck.x,
        "truck_y": truck.y,
        "truck_yaw": truck.yaw,
        **{f"start_{k}": float(v) for k, v in zip(("x", "y", "theta", "gamma"), start)},
        "skip_reason": planning.reason,
        "confirmed_unreachable": planning.confirmed_unreachable,
        **planning_columns(planning),
        "rss_mb": rss_mb,
    }


def planning_columns(planning) -> dict:
    """A cycle's planning: tries, the stated latency and the wait it caused (simulated s, in the result),
    the measured wall times beside (the planner's own, and what the shift's process waited for it)."""
    return {
        "planning_attempts": planning.attempts,
        "plan_retried": planning.retried,
        "plan_latency_s": planning.latency_s,
        "plan_wait_s": planning.wait_s,
        "planning_wall_s": planning.wall_time_s,
        "plan_blocked_wall_s": planning.blocked_wall_s,
    }


PHASES = ("fill_s", "haul_s", "lift_s", "boom_wait_s", "dump_s", "return_s", "lower_s", "lower_wait_s")
"""The phase columns of ``cycles.csv`` whose means ``shift.json`` holds (``mean_<phase>``)."""


def driving_cycle_s(row: dict) -> float:
    """A cycle's driving cycle (s, module docstring): ``cycle_time_s - fill_s - dump_s`` (a phase missing
    from an older file counts 0)."""
    return float(row["cycle_time_s"] - (row.get("fill_s") or 0.0) - (row.get("dump_s") or 0.0))


def summarize(rows: list[dict], working_hour_min: float = 60.0) -> dict:
    """The ``shift.json`` figures of the module docstring, from the cycle rows; ``working_hour_min`` (min)."""
    ran = [r for r in rows if r["status"] != "skipped"]
    count = {
        s: sum(r["status"] == s for r in rows) for s in ("completed", "safe_stopped", "diverged", "collided", "skipped")
    }
    # A skipped cycle's time is the machine's wait for its planner (0 in files from before issue 26).
    hours = sum(r["cycle_time_s"] or 0.0 for r in rows) / 3600.0
    waits = [r.get("plan_wait_s") or 0.0 for r in rows]
    tonnes = sum(r["payload_t"] or 0.0 for r in ran)
    trac = sum(r["traction_work_kj"] or 0.0 for r in ran)
    brake = sum(r["braking_work_kj"] or 0.0 for r in ran)
    lift = sum(r.get("lift_work_kj") or 0.0 for r in ran)
    efficiency = working_hour_min / 60.0
    per_hour = (lambda x: x / hours) if hours > 0 else (lambda x: 0.0)
    errors = [r["mean_error_m"] for r in ran if r["mean_error_m"] is not None]
    driving = [driving_cycle_s(r) for r in rows if r["status"] == "completed"]
    mean_driving = float(np.mean(driving)) if driving else math.nan
    return {
        "cycles": len(rows),
        "done": count["completed"],
        "skipped": count["skipped"],
        "skipped_confirmed_unreachable": sum(
            bool(r["confirmed_unreachable"]) for r in rows if r["status"] == "skipped"
        ),
        "safe_stopped": count["safe_stopped"],
        "diverged": count["diverged"],
        "collided": count["collided"],
        "collision_samples": sum(r["collisions"] or 0 for r in ran),
        "safe_stops": sum(r["safe_stops"] or 0 for r in ran),
        "recoveries": sum(bool(r.get("recovery")) for r in ran),
        "recoveries_done": sum(r.get("recovery") == "done" for r in ran),
        "recovery_total_s": sum(r.get("recovery_s") or 0.0 for r in ran),
        "replans": sum(r["replans"] or 0 for r in ran),
        "replan_failures": sum(r["replan_failures"] or 0 for r in ran),
        "simulated_time_h": hours,
        "cycles_per_hour": per_hour(count["completed"]),
        "payload_t": tonnes,
        "tonnes_per_hour": per_hour(tonnes),
        "mean_cycle_time_s": float(np.mean([r["cycle_time_s"] for r in ran])) if ran else 0.0,
        **{f"mean_{k}": _mean([r.get(k) for r in ran]) for k in PHASES},
        "mean_driving_cycle_s": mean_driving,
        "driving_cycles_per_hour": 3600.0 / mean_driving if driving and mean_driving > 0 else math.nan,
        "mean_fill_factor": _mean([r.get("fill_factor") for r in ran]),
        "boom_wait_total_s": sum(r.get("boom_wait_s") or 0.0 for r in ran),
        "working_hour_min": working_hour_min,
        "cycles_per_working_hour": per_hour(count["completed"]) * efficiency,
        "tonnes_per_working_hour": per_hour(tonnes) * efficiency,
        "min_tipping_margin": min(
            (r["min_tipping_margin"] for r in ran if r.get("min_tipping_margin") is not None), default=math.nan
        ),
        "mean_tracking_error_m": float(np.mean(errors)) if errors else math.nan,
        "traction_work_kj": trac,
        "braking_work_kj": brake,
        "traction_energy_per_tonne_kj": trac / tonnes if tonnes > 0 else math.nan,
        "braking_energy_per_tonne_kj": brake / tonnes if tonnes > 0 else math.nan,
        "lift_work_kj": lift,
        "lift_energy_per_tonne_kj": lift / tonnes if tonnes > 0 else math.nan,
        "direction_changes_per_cycle": float(np.mean([r["direction_changes"] for r in ran])) if ran else 0.0,
        "min_clearance_m": min((r["min_clearance_m"] for r in ran), default=math.inf),
        "min_frame_clearance_m": min((r["min_frame_clearance_m"] for r in ran), default=math.inf),
        "plan_wait_s": float(sum(waits)),
        "mean_plan_wait_s": float(np.mean(waits)) if rows else 0.0,
        "plan_retried": sum(bool(r.get("plan_retried")) for r in rows),
        "planning_wall_s": sum(r["planning_wall_s"] or 0.0 for r in rows),
        "plan_blocked_wall_s": sum(r.get("plan_blocked_wall_s") or 0.0 for r in rows),
        "tracking_wall_s": sum(r["tracking_wall_s"] or 0.0 for r in ran),
    }


def _mean(values) -> float:
    """The mean of the values that are there (NaN when none is)."""
    kept = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return float(np.mean(kept)) if kept else math.nan


def _fmt(value, spec: str) -> str:
    """``value`` formatted, or "n/a" for a figure ``shift.json`` holds as null (its ``null_reasons`` say why)."""
    return "n/a" if value is None or (isinstance(value, float) and not math.isfinite(value)) else format(value, spec)


def shift_table(shifts: dict[str, dict]) -> str:
    """A markdown table of ``shift.json`` summaries, one row per label (site, tracker)."""
    head = (
        "| shift | done / cycles | skipped (confirmed unreachable) | safe-stopped | collided | cycles/h | t/h | "
        "traction kJ/t | braking kJ/t | mean error (m) | min axle clearance (m) | min frame clearance (m) | "
        "safe stops | replans (failed) | "
        "direction changes / cycle | driving cycles/h |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for label, s in shifts.items():
        lines.append(
            f"| {label} | {s['done']} / {s['cycles']} | {s['skipped']} ({s['skipped_confirmed_unreachable']}) | "
            f"{s['safe_stopped']} | {s['collided']} | {s['cycles_per_hour']:.1f} | {s['tonnes_per_hour']:.0f} | "
            f"{_fmt(s['traction_energy_per_tonne_kj'], '.1f')} | {_fmt(s['braking_energy_per_tonne_kj'], '.1f')} | "
            f"{_fmt(s['mean_tracking_error_m'], '.3f')} | {_fmt(s['min_clearance_m'], '.2f')} | "
            f"{_fmt(s.get('min_frame_clearance_m'), '.2f')} | {s['safe_stops']} | "
            f"{s['replans']} ({s['replan_failures']}) | {s['direction_changes_per_cycle']:.1f} | "
            f"{_fmt(s.get('driving_cycles_per_hour'), '.1f')} |"
        )
    return "\n".join(lines)
