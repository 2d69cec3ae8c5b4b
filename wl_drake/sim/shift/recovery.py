r"""A return to the pile after a cycle that ended short of it (:mod:`wl_drake.planning.shift_return`).

After cycle k has run, the machine's rear axle is measured against where the plan in force ends (the
loading pose). Farther than ``ShiftSettings.return_distance_m``:

1. the return is planned from the measured pose on cycle k's site (its truck where it stood), in this
   process; the plan is available ``ShiftSettings.return_latency_s`` of simulated time later (rounded
   up to whole planner periods, as a cycle's plan), the machine standing meanwhile;
2. it is put in force and driven to its end, empty, by the shift's tracker, supervisor and replanner;
3. its logged samples are judged by the machine's outline, as a cycle's (every sample, the frames and
   the bucket), and the return is booked in cycle k's row: its time is in the cycle's time (the cycle
   is not over until the machine is back), its collisions in the cycle's.

A return that does not plan, or ends farther than the distance again (a stop on the way), is booked
with its reason; the next cycle then starts from where the machine stands, as before returns existed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wl_drake.model import assess_outline
from wl_drake.planning import plan_return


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


def return_if_short(loop, job, plan, scenario) -> Recovery | None:
    """Drive ``loop``'s machine back to where ``plan`` (the cycle's plan in force, just driven on
    ``scenario``) ends when it stands farther than the shift's ``return_distance_m`` from it; None
    when it stands nearer (module docstring)."""
    t_end, x = loop.measured()
    goal = np.asarray(plan.halves[-1].x[-1], float)
    distance = float(np.hypot(*(x[:2] - goal[:2])))
    limit = job.shift.return_distance_m
    if distance <= limit:
        return None
    planned = plan_return(scenario, x, 0.0, cfg=job.planner, settings=job.shift)
    Ts = scenario.planner.Ts
    t_plan = t_end + Ts * math.ceil(job.shift.return_latency_s / Ts - 1e-9)
    loop.rest_until(t_plan)
    if planned.plan is None:
        return Recovery("failed", distance, t_plan - t_end, planned.reason, planning_wall_s=planned.wall_time_s)
    result = loop.drive(replace(planned.plan, t0=t_plan), scenario)
    outline = assess_outline(result.x, scenario.vehicle, scenario.rectangles())
    t_back, x_back = loop.measured()
    miss = float(np.hypot(*(x_back[:2] - goal[:2])))
    stopped = miss > limit
    return Recovery(
        "stopped" if stopped else "done",
        distance,
        t_back - t_end,
        f"ended {miss:.2f} m from the loading pose ({result.safe_stop_reason or 'no safe stop'})" if stopped else "",
        outline.min_frame_clearance,
        int(np.count_nonzero(outline.collided_samples)),
        len(result.safe_stops),
        planned.wall_time_s,
    )
