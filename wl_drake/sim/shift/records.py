"""What a shift's driver keeps of a cycle it ran: its logs, forces, plan in force and return."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wl_drake.planning import Plan
from wl_drake.sim.shift.recovery import Recovery
from wl_drake.sim.shift.work import CycleWork
from wl_drake.sim.simulate import RunResult


@dataclass
class CycleRun:
    """What the simulation of one cycle logged, for its row."""

    result: RunResult
    """The cycle's logs (the loggers hold this cycle only), its stops from this cycle on."""
    forces: np.ndarray | None
    """(K, 2) [F_t, F_b] of the force log, None when the plant logs none."""
    final: Plan
    """The plan in force at the cycle's end: a replan may have lengthened it."""
    t_start: float
    t_end: float
    work: CycleWork | None = None
    """The cycle model's part of the cycle (fill, boom)."""
    t_arrive: float = 0.0
    """When half 0 of the plan in force ended at the unloading pose (s)."""
    recovery: Recovery | None = None
    """The return to the pile after the cycle (:mod:`.recovery`), None when it ended there."""


def stops_of_cycle(result: RunResult, t_c: float) -> RunResult:
    """``result`` with only the safe stops of the cycle that began at ``t_c`` (s). A stop latched in the
    last cycle is released at the supervisor's first check of this one, but its record in the
    supervisor's Context stays the last cycle's: kept, this cycle's metrics would end their tracking at
    it, before the cycle began (and find no sample)."""
    result = replace(result, safe_stops=[st for st in result.safe_stops if st.t >= t_c - 1e-9])
    if not (result.safe_stop_reason and result.safe_stop_t < t_c - 1e-9):
        return result
    return replace(
        result,
        safe_stop_t=math.nan,
        safe_stop_pose=np.full(4, np.nan),
        safe_stop_clearance_m=math.nan,
        safe_stop_reason="",
    )
