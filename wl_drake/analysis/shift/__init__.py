"""A working shift: many loading cycles in a row, the truck placed anew each time (``wl-drake operate``)."""

from wl_drake.analysis.shift.planning import CyclePlan, plan_shift_cycle, start_pose
from wl_drake.analysis.shift.rows import COLUMNS, WALL_COLUMNS, energy_kj, read_rows, summarize
from wl_drake.analysis.shift.runner import (
    CYCLES_NAME,
    PATHS_NAME,
    SHIFT_KIND,
    STATE_NAME,
    SUMMARY_NAME,
    ShiftJob,
    check_shift_folder,
    no_cycle_ran,
    resident_mb,
    run_shift,
)
from wl_drake.analysis.shift.settings import SHIFT_EXTRA_KNOTS, ShiftSettings

__all__ = ["COLUMNS", "CYCLES_NAME", "CyclePlan", "PATHS_NAME", "SHIFT_EXTRA_KNOTS", "SHIFT_KIND", "STATE_NAME", "SUMMARY_NAME",
           "ShiftJob", "ShiftSettings", "WALL_COLUMNS", "check_shift_folder", "energy_kj", "no_cycle_ran", "plan_shift_cycle",
           "read_rows", "resident_mb", "run_shift", "start_pose", "summarize"]
