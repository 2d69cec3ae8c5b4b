"""A working shift's driver: many loading cycles in a row in one diagram and one Simulator."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.sim.shift.driver": (
            "CycleRun",
            "SHIFT_COLLISION_MODEL",
            "SHIFT_TIMING",
            "ShiftBook",
            "ShiftJob",
            "ShiftLoop",
            "ShiftState",
            "checked_job",
            "drive_shift",
        )
    },
)

__all__ = [
    "CycleRun",
    "SHIFT_COLLISION_MODEL",
    "SHIFT_TIMING",
    "ShiftBook",
    "ShiftJob",
    "ShiftLoop",
    "ShiftState",
    "checked_job",
    "drive_shift",
]
