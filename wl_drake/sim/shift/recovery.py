r"""A return to the pile after a cycle that ended short of it (:mod:`wl_drake.planning.shift_return`).

After cycle k has run, the machine's rear axle is measured against where the plan in force ends (the
loading pose). Farther than ``ShiftSettings.return_distance_m``, or turned farther than
``return_heading_rad`` from its heading:

1. the return is planned from the measured pose on cycle k's site (its truck where it stood), in this
   process; the plan is available ``ShiftSettings.return_latency_s`` of simulated time per half planned
   or tried later (rounded up to whole planner periods, as a cycle's plan; a K-turn tried after the
   forward and the reversing return is four), the machine held at rest meanwhile where it was
   planned from (:func:`~wl_drake.planning.hold_plan`, tracked as any plan: a cycle that ended short
   may still be rolling, or tracking towards its plan's end);
2. it is put in force and driven to its end, empty, by the shift's tracker, supervisor and replanner;
3. the logged samples of the wait and of the return are judged by the machine's outline, as a cycle's
   (every sample, the frames and the bucket), and the return is booked in cycle k's row: its time is in
   the cycle's time (the cycle is not over until the machine is back), its collisions, stops, replans,
   energy and path in the cycle's (:attr:`Recovery.driven`).

A return that does not plan, or ends farther than the distance again (a stop on the way), is booked
with its reason; the next cycle is then planned from where the machine stands (the shift's driver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wl_drake.model import assess_outline, wrap_angle
from wl_drake.planning import hold_plan, plan_return


@dataclass
class Recovery:
    """What a return to the pile did (module docstring)."""

    status: str
    """'done' (back within the distance), 'stopped' (driven, ended farther: a stop on the way) or
    'failed' (it did not plan)."""
    distance_m: float
    """How far the rear axle stood from the plan's end when the cycle ended (m)."""
    duration_s: float
    """Simulated time from the cycle's end to the return's end, the wait for its plan included (s)."""
    reason: str = ""
    """Why it failed or stopped; empty when done."""
    min_frame_clearance_m: float = math.inf
    """Either frame's least distance to any obstacle over its samples (m), by the outline."""
    collisions: int = 0
    """Its logged samples with the machine's outline inside an obstacle."""
    safe_stops: int = 0
    planning_wall_s: float = 0.0
    """Measured: the planner's wall time for it (s), not in the result."""
    driven: tuple = ()
    """(:class:`~wl_drake.sim.RunResult`, forces or None) of the wait for the plan and of the return, in
    order: what the machine did after the cycle's logs, for the cycle's energy, replans and path."""


def return_if_short(loop, job, plan, scenario) -> Recovery | None:
    """Drive ``loop``'s machine back to where ``plan`` (the cycle's plan in force, just driven on
    ``scenario``) ends when it stands farther than the shift's ``return_distance_m`` from it or is
    turned farther than its ``return_heading_rad``; None when it stands there (module docstring)."""
    t_end, x = loop.measured()
    goal = np.asarray(plan.halves[-1].x[-1], float)
    distance = float(np.hypot(*(x[:2] - goal[:2])))
    if _there(x, goal, job.shift):
        return None
    planned = plan_return(scenario, x, 0.0, cfg=job.planner, settings=job.shift)
    Ts = scenario.planner.Ts
    wait = Ts * math.ceil(job.shift.return_latency_s * max(planned.attempts, 1) / Ts - 1e-9)
    driven = [loop.drive(hold_plan(scenario, x, wait, job.planner, t_end), scenario)] if wait > 0 else []
    t_plan, _ = loop.measured()
    if planned.plan is not None:
        driven.append(loop.drive(replace(planned.plan, t0=t_plan), scenario))
    samples = np.vstack([r.x for r, _ in driven]) if driven else x[None, :4]
    outline = assess_outline(samples, scenario.vehicle, scenario.rectangles())
    t_back, x_back = loop.measured()
    if planned.plan is None:
        status, reason = "failed", planned.reason
    elif not _there(x_back, goal, job.shift):
        miss = float(np.hypot(*(x_back[:2] - goal[:2])))
        turned = abs(wrap_angle(x_back[2] - goal[2]))
        why = driven[-1][0].safe_stop_reason or "no safe stop"
        status, reason = "stopped", f"ended {miss:.2f} m and {turned:.2f} rad from the loading pose ({why})"
    else:
        status, reason = "done", ""
    return Recovery(
        status,
        distance,
        t_back - t_end,
        reason,
        outline.min_frame_clearance,
        int(np.count_nonzero(outline.collided_samples)),
        sum(len(r.safe_stops) for r, _ in driven),
        planned.wall_time_s,
        tuple(driven),
    )


def _there(x, goal, settings) -> bool:
    """Whether the rear-axle state ``x`` stands at ``goal`` within the shift's return distance and heading."""
    near = float(np.hypot(*(x[:2] - goal[:2]))) <= settings.return_distance_m
    return near and abs(wrap_angle(float(x[2] - goal[2]))) <= settings.return_heading_rad
