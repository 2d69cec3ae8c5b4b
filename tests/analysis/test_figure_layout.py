"""Figures people read (issue 15, item 21): legends beside the data, not over it; one colour per
controller in every figure."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from wl_drake.analysis import run_cycle
from wl_drake.analysis.report import commands_figure
from wl_drake.analysis.sweep import sweep_figure
from wl_drake.sim import CycleSettings
from wl_drake.viz import controller_color

pytestmark = pytest.mark.loop


def _drawn(fig):
    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


@pytest.fixture(scope="module")
def lpv_run(default_scenario, default_plan):
    result, _ = run_cycle(
        default_scenario, default_plan, controller="lpv", plant="kinematic", settings=CycleSettings(), quiet=True
    )
    return result


def test_commands_legends_cover_no_data(lpv_run, default_plan):
    """Fig. 7 / commands.png: the legend used to hide the commands at t = 33-40 s."""
    fig = commands_figure(lpv_run, default_plan)
    renderer = _drawn(fig)
    for ax in fig.axes:
        box = ax.get_legend().get_window_extent(renderer)
        inside = 0
        for line in ax.get_lines():
            xy = ax.transData.transform(np.column_stack(line.get_data()).astype(float))
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            inside += int(
                np.count_nonzero(
                    (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)
                )
            )
        assert inside == 0, f"{ax.get_title()}: {inside} data points under the legend"


def _rows(rng):
    rows = []
    for c in ("lpv", "lti", "nl"):
        for i in range(30):
            mean = float(rng.uniform(0.05, 0.4))
            rows.append(
                {
                    "controller": c,
                    "run": i,
                    "status": "completed",
                    "mean_abs_tracking_error_m": mean,
                    "max_tracking_error_m": float(rng.uniform(0.2, 3.0)),
                }
            )
    return rows


def test_sweep_figure_colours_and_divergence_label(tmp_path):
    """sweep.png: LTI-MPC was orange (red everywhere else); the 'diverged above 2 m' label sat
    behind the legend."""
    fig = sweep_figure(_rows(np.random.default_rng(0)), order=("nl", "lpv", "lti"))
    renderer = _drawn(fig)
    for ax in fig.axes:
        for line in ax.get_lines():
            label = line.get_label()
            for name, c in (("LPV-MPC", "lpv"), ("LTI-MPC", "lti"), ("NL-MPC", "nl")):
                if label.startswith(name):
                    assert line.get_color() == controller_color(c), label
    ax = fig.axes[1]
    legend = ax.get_legend().get_window_extent(renderer)
    texts = [t for t in ax.texts if t.get_text().startswith("diverged above")]
    assert len(texts) == 1
    assert not texts[0].get_window_extent(renderer).overlaps(legend)
