"""A working shift: many loading cycles in a row, the truck placed anew each time (``wl-drake operate``)."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(__name__, {
    "wl_drake.analysis.shift.planning": ("CyclePlan", "plan_shift_cycle", "start_pose"),
    "wl_drake.analysis.shift.rows": ("COLUMNS", "WALL_COLUMNS", "energy_kj", "read_rows", "summarize"),
    "wl_drake.analysis.shift.runner": ("CYCLES_NAME", "PATHS_NAME", "SHIFT_KIND", "STATE_NAME", "SUMMARY_NAME",
                                       "ShiftJob", "check_shift_folder", "no_cycle_ran", "resident_mb", "run_shift"),
    "wl_drake.analysis.shift.settings": ("SHIFT_EXTRA_KNOTS", "ShiftSettings"),
})

__all__ = ["COLUMNS", "CYCLES_NAME", "CyclePlan", "PATHS_NAME", "SHIFT_EXTRA_KNOTS", "SHIFT_KIND", "STATE_NAME", "SUMMARY_NAME",
           "ShiftJob", "ShiftSettings", "WALL_COLUMNS", "check_shift_folder", "energy_kj", "no_cycle_ran", "plan_shift_cycle",
           "read_rows", "resident_mb", "run_shift", "start_pose", "summarize"]
