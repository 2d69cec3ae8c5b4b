"""Monte Carlo sweeps of the closed loop on Dask."""

from wl_drake.analysis.sweep.sweep import (
    COLUMNS,
    CONFIG_NAME,
    CSV_NAME,
    DRAW_COLUMNS,
    FIGURE_NAME,
    METRIC_COLUMNS,
    PLAN_NAME,
    STATUSES,
    SUMMARY_NAME,
    CsvLog,
    Draw,
    RunTask,
    SweepConfig,
    SweepRanges,
    crashed_row,
    draw_runs,
    load_plan_for,
    nominal_params,
    plan_digest,
    read_rows,
    run_sweep,
    run_task,
    summarize,
    summary_table,
    sweep_figure,
    write_summary,
)

__all__ = ["COLUMNS", "CONFIG_NAME", "CSV_NAME", "CsvLog", "DRAW_COLUMNS", "Draw", "FIGURE_NAME", "METRIC_COLUMNS", "PLAN_NAME", "RunTask", "STATUSES", "SUMMARY_NAME", "SweepConfig", "SweepRanges", "crashed_row", "draw_runs", "load_plan_for", "nominal_params", "plan_digest", "read_rows", "run_sweep", "run_task", "summarize", "summary_table", "sweep_figure", "write_summary"]
