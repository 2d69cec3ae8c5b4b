"""The sweep's figure, ``sweep.png``: empirical CDFs of the per-run tracking errors."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from wl_drake.analysis.metrics import DIVERGENCE_M
from wl_drake.analysis.sweep.rows import _controllers
from wl_drake.control import controller_label
from wl_drake.viz import controller_color


def sweep_figure(rows: list[dict], *, order=(), fig: Figure | None = None) -> Figure:
    """Empirical CDFs of the per-run mean and max tracking errors, one line per controller
    (controllers in ``order``, then as they appear in ``rows``; crashed runs left out).

    Pure, as :mod:`wl_drake.analysis.report`'s figures: matplotlib's Figure API, no pyplot.
    """
    fig = fig or Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, col, title in zip(
        axes,
        ("mean_abs_tracking_error_m", "max_tracking_error_m"),
        ("per-run mean tracking error", "per-run max tracking error"),
    ):
        for c in _controllers(rows, order):
            v = np.sort(
                [
                    r[col]
                    for r in rows
                    if r["controller"] == c
                    and r["status"] != "crashed"
                    and r[col] is not None
                    and math.isfinite(r[col])
                ]
            )
            if len(v) == 0:
                continue
            ax.step(
                v,
                np.arange(1, len(v) + 1) / len(v),
                where="post",
                color=controller_color(c),
                label=f"{controller_label(c)} (n = {len(v)}, p95 {np.percentile(v, 95):.3f} m)",
            )
        if col == "max_tracking_error_m":
            ax.axvline(DIVERGENCE_M, color="0.4", linestyle="--", linewidth=1.0)
            # Upright beside the line, in the upper half: the legend sits in the lower right.
            ax.annotate(
                f"diverged above {DIVERGENCE_M:g} m",
                (DIVERGENCE_M, 0.97),
                xytext=(-3, 0),
                textcoords="offset points",
                fontsize=8,
                color="0.3",
                rotation=90,
                ha="right",
                va="top",
            )
        ax.set_xlabel(f"{title.split('per-run ')[1]} (m)")
        ax.set_ylabel("fraction of runs")
        ax.set_title(title)
        ax.set_ylim(0.0, 1.02)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    return fig
