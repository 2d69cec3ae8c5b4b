"""What the planner and NL-MPC share: Euler-defect and clearance constraints with analytic gradients, tuned solver options."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.optim.autodiff": ("chain", "values"),
        "wl_drake.optim.clearance": ("ClearanceChunk", "axle_clearances", "axle_positions"),
        "wl_drake.optim.defects": ("EulerDefects", "FreeEulerDefects", "augment", "offset_jacobian"),
        "wl_drake.optim.outline_rows": ("OutlineChunk", "constrained_pairs", "machine_clearances", "outline_rows"),
        "wl_drake.optim.solvers": (
            "MAX_ITERATIONS",
            "TUNED_IPOPT",
            "drake_warnings_silenced",
            "ipopt_options",
            "snopt_options",
            "solve",
            "solver_options",
            "status_text",
        ),
    },
)

__all__ = [
    "ClearanceChunk",
    "EulerDefects",
    "FreeEulerDefects",
    "OutlineChunk",
    "MAX_ITERATIONS",
    "TUNED_IPOPT",
    "augment",
    "axle_clearances",
    "axle_positions",
    "chain",
    "constrained_pairs",
    "drake_warnings_silenced",
    "ipopt_options",
    "offset_jacobian",
    "machine_clearances",
    "outline_rows",
    "snopt_options",
    "solve",
    "solver_options",
    "status_text",
    "values",
]
