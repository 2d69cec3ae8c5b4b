"""A working shift: many loading cycles in a row, the truck placed anew each time (``wl-drake operate``):
the rows and summary booked, the job into its folder, the figure."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.analysis.shift.rows": ("energy_kj", "summarize"),
        "wl_drake.analysis.shift.runner": ("NULL_REASONS", "no_cycle_ran", "resident_mb", "run_shift"),
    },
)

__all__ = ["NULL_REASONS", "energy_kj", "no_cycle_ran", "resident_mb", "run_shift", "summarize"]
