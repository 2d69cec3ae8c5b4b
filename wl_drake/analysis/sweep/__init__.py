"""Monte Carlo sweeps of the loading cycle: many closed loops under random conditions, on Dask."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(__name__, {
    "wl_drake.analysis.sweep.draws": ("Draw", "SweepRanges", "draw_runs", "nominal_params"),
    "wl_drake.analysis.sweep.figure": ("sweep_figure",),
    "wl_drake.analysis.sweep.rows": ("COLUMNS", "DRAW_COLUMNS", "METRIC_COLUMNS", "STATUSES", "CsvLog", "RunTask",
                                     "crashed_row", "read_rows", "run_task", "summarize", "summary_table"),
    "wl_drake.analysis.sweep.runner": ("CONFIG_NAME", "CSV_NAME", "FIGURE_NAME", "MAX_RUNS", "PLAN_NAME",
                                       "SUMMARY_NAME", "SweepConfig", "check_sweep_args", "check_sweep_folder",
                                       "load_plan_for", "max_workers", "plan_digest", "run_sweep", "write_summary"),
})

__all__ = ["COLUMNS", "CONFIG_NAME", "CSV_NAME", "CsvLog", "DRAW_COLUMNS", "Draw", "FIGURE_NAME", "MAX_RUNS", "METRIC_COLUMNS", "PLAN_NAME", "RunTask", "STATUSES", "SUMMARY_NAME", "SweepConfig", "SweepRanges", "check_sweep_args", "check_sweep_folder", "crashed_row", "draw_runs", "load_plan_for", "max_workers", "nominal_params", "plan_digest", "read_rows", "run_sweep", "run_task", "summarize", "summary_table", "sweep_figure", "write_summary"]
