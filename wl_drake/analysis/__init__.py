"""Metrics, the jobs behind the command line (run, compare, burden), sweeps and figures."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(__name__, {
    "wl_drake.analysis.comparison": ("PAPER_TABLE3", "compare", "seed_settings", "table3"),
    "wl_drake.analysis.computational_burden": ("burden", "burden_inputs", "burden_table"),
    "wl_drake.analysis.identification": ("Identification", "articulation_response", "fit_quality", "identify",
                                         "model_json", "predict", "run_identification", "save_model",
                                         "speed_response", "variance_explained", "write_identification"),
    "wl_drake.analysis.identification_runs": ("PAYLOAD_STATES", "CommandSignal", "ExperimentRun", "fit_signal",
                                              "held_out_signal", "identification_table", "run_experiment"),
    "wl_drake.analysis.jobs": ("draw_run", "export_diagram", "get_plan", "plan_summary", "run_cycle", "run_ok",
                               "run_summary", "save_plan_outputs", "say", "write_run"),
    "wl_drake.analysis.limits": ("MAX_REPEATS", "MAX_RUNS", "MAX_SEEDS", "max_workers"),
    "wl_drake.analysis.metrics": ("DIVERGENCE_M", "compute_metrics", "polyline_distance", "tracking_errors"),
    "wl_drake.analysis.report": ("OUTLINE_EVERY", "PLAN_COLOR", "Artists", "angles_figure", "articulation_rate",
                                 "burden_figure", "commands_figure", "plan_figure", "plot_angles", "plot_inputs",
                                 "plot_plan", "plot_site", "plot_tracking", "plot_tracking_error", "run_figures",
                                 "tracking_figure"),
    "wl_drake.analysis.sweep": ("COLUMNS", "CONFIG_NAME", "CSV_NAME", "DRAW_COLUMNS", "FIGURE_NAME",
                                "METRIC_COLUMNS", "PLAN_NAME", "STATUSES", "SUMMARY_NAME", "CsvLog", "Draw",
                                "RunTask", "SweepConfig", "SweepRanges", "check_sweep_args", "check_sweep_folder",
                                "crashed_row", "draw_runs", "load_plan_for", "nominal_params",
                                "plan_digest", "read_rows", "run_sweep", "run_task", "summarize", "summary_table",
                                "sweep_figure", "write_summary"),
    "wl_drake.control": ("SHIPPED_MODEL", "load_model", "shipped_model"),
    "wl_drake.model": ("ArticulationModel", "FitQuality", "IdentifiedModel", "PayloadStateModel", "SpeedLoopModel"),
})

__all__ = ["SHIPPED_MODEL", "ArticulationModel", "FitQuality", "Identification", "IdentifiedModel", "PayloadStateModel", "SpeedLoopModel", "articulation_response", "fit_quality", "identify", "load_model", "model_json", "predict", "run_identification", "save_model", "shipped_model", "speed_response", "variance_explained", "write_identification", "PAYLOAD_STATES", "CommandSignal", "ExperimentRun", "fit_signal", "identification_table", "run_experiment", "held_out_signal", "Artists", "COLUMNS", "CONFIG_NAME", "CSV_NAME", "CsvLog", "DIVERGENCE_M", "DRAW_COLUMNS", "Draw", "FIGURE_NAME", "MAX_REPEATS", "MAX_RUNS", "MAX_SEEDS", "METRIC_COLUMNS", "OUTLINE_EVERY", "PAPER_TABLE3", "PLAN_COLOR", "PLAN_NAME", "RunTask", "STATUSES", "SUMMARY_NAME", "SweepConfig", "SweepRanges", "angles_figure", "articulation_rate", "burden", "burden_figure", "burden_inputs", "burden_table", "check_sweep_args", "check_sweep_folder", "commands_figure", "compare", "compute_metrics", "crashed_row", "draw_run", "draw_runs", "export_diagram", "get_plan", "load_plan_for", "max_workers", "nominal_params", "plan_digest", "plan_figure", "plan_summary", "plot_angles", "plot_inputs", "plot_plan", "plot_site", "plot_tracking", "plot_tracking_error", "polyline_distance", "read_rows", "run_cycle", "run_figures", "run_ok", "run_summary", "run_sweep", "run_task", "save_plan_outputs", "say", "seed_settings", "summarize", "summary_table", "sweep_figure", "table3", "tracking_errors", "tracking_figure", "write_run", "write_summary"]
