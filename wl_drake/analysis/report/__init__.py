"""Figures of plans, runs, comparisons and the burden study (paper Sec. 5, Figs. 5-8).

Pure plotting: every function draws on :class:`matplotlib.figure.Figure` objects it creates
itself (or on axes it is given) and returns them; nothing touches ``matplotlib.pyplot``, so
no GUI backend is ever selected and nothing is shown. Save a figure with ``fig.savefig(path)``.
Colours and drawn shapes shared with the Meshcat views are :mod:`wl_drake.viz`'s.
"""

from wl_drake.analysis.report.artists import Artists
from wl_drake.analysis.report.burden import burden_figure
from wl_drake.analysis.report.plans import OUTLINE_EVERY, plan_figure, plot_inputs, plot_plan, plot_site
from wl_drake.analysis.report.tracking import (
    PLAN_COLOR,
    angles_figure,
    articulation_rate,
    commands_figure,
    plot_angles,
    plot_tracking,
    plot_tracking_error,
    run_figures,
    tracking_figure,
)

__all__ = [
    "Artists",
    "OUTLINE_EVERY",
    "PLAN_COLOR",
    "angles_figure",
    "articulation_rate",
    "burden_figure",
    "commands_figure",
    "plan_figure",
    "plot_angles",
    "plot_inputs",
    "plot_plan",
    "plot_site",
    "plot_tracking",
    "plot_tracking_error",
    "run_figures",
    "tracking_figure",
]
