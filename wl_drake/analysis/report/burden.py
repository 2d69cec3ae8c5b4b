"""The computational-burden figure (paper Fig. 8): per-step solve time vs horizon."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter

from wl_drake.control import controller_label, ordered
from wl_drake.viz import controller_color


def _stats_at(stats: Mapping, horizon) -> Mapping | None:
    """The statistics at ``horizon``, whether burden.json keyed it as a string or an int."""
    for key in (str(horizon), horizon, int(horizon) if float(horizon).is_integer() else None):
        if key is not None and key in stats:
            return stats[key]
    return None


def burden_figure(burden: Mapping) -> Figure:
    """Paper Fig. 8: median per-step solve time vs horizon, p5-p95 as error bars and band.

    ``burden = {"horizons": [5, 10, ...], "controllers": {"lpv": {"5": {"median_s",
    "p5_s", "p95_s", "max_s", ...}, ...}, ...}}``; horizon keys may be strings or
    ints, missing horizons are skipped. Times are shown in ms on a log axis; maxima
    as small crosses. Controllers in the paper's order.
    """
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    horizons = sorted(burden.get("horizons", []))
    controllers = burden.get("controllers", {})
    names = ordered(controllers)
    # Nudge the trackers apart along x so that error bars at one horizon do not overlap.
    dodge = 0.012 * (max(horizons) - min(horizons) if len(horizons) > 1 else 1.0)
    for j, name in enumerate(names):
        stats = controllers[name]
        rows = [(h, _stats_at(stats, h)) for h in horizons]
        rows = [(h, s) for h, s in rows if s is not None]
        if not rows:
            continue
        h = np.array([r[0] for r in rows], dtype=float) + (j - 0.5 * (len(names) - 1)) * dodge
        med = 1e3 * np.array([r[1]["median_s"] for r in rows], dtype=float)
        p5 = 1e3 * np.array([r[1].get("p5_s", r[1]["median_s"]) for r in rows], dtype=float)
        p95 = 1e3 * np.array([r[1].get("p95_s", r[1]["median_s"]) for r in rows], dtype=float)
        color = controller_color(name)
        ax.fill_between(h, p5, p95, color=color, alpha=0.15, lw=0)
        ax.errorbar(
            h,
            med,
            yerr=np.vstack([med - p5, p95 - med]).clip(min=0.0),
            color=color,
            marker="o",
            ms=5,
            lw=1.6,
            capsize=4,
            label=f"{controller_label(name)} (median, p5-p95)",
        )
        mx = [1e3 * r[1]["max_s"] for r in rows if "max_s" in r[1]]
        if len(mx) == len(rows):
            ax.plot(h, mx, ls="none", marker="x", ms=5, color=color, alpha=0.7)
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    if horizons:
        ax.set_xticks(horizons)
    ax.set_xlabel("prediction horizon N (steps)")
    ax.set_ylabel("computation time per step (ms)")
    ax.grid(True, which="both", alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        handles.append(Line2D([], [], ls="none", marker="x", color="0.3", label="maximum"))
        # Beside the axes, not in them: wherever it sat inside, some machine's maxima fell under it.
        ax.legend(handles=handles, fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_title("Computational burden of the trackers")
    return fig
