"""The shift's figure, ``shift.png``: per cycle its time, tracking error and energy; every driven path
over the site with each cycle's truck where it stood."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon
from matplotlib.ticker import MaxNLocator

from wl_drake.analysis.report.plans import plot_site
from wl_drake.site.truck import TRUCK, TruckPose, place_truck
from wl_drake.store.shift_files import CYCLES_NAME, PATHS_NAME, read_paths, read_rows
from wl_drake.viz.shift_recording import CycleView, record_shift_html

FIGURE_NAME = "shift.png"
_STATUS_COLOR = {
    "completed": "tab:green",
    "safe_stopped": "tab:orange",
    "diverged": "tab:purple",
    "collided": "tab:red",
    "skipped": "0.6",
}


def shift_figure(
    out: Path, scenario, *, save: bool = True, into: Path | None = None, collision_model: str = "points"
) -> Figure:
    """Draw ``shift.png`` from the shift's ``cycles.csv`` and ``paths.csv`` in ``out`` (Figure API, no pyplot),
    saved into ``into`` (default: ``out``; a command stages it there); the obstacles' margins of the
    shift's ``collision_model``."""
    out = Path(out)
    rows = read_rows(out / CYCLES_NAME)
    paths = read_paths(out / PATHS_NAME)
    fig = Figure(figsize=(13, 7.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.15, 1.0))
    site_ax = fig.add_subplot(grid[:, 1])
    time_ax, error_ax, energy_ax = (fig.add_subplot(grid[i, 0]) for i in range(3))
    cycles = np.array([r["cycle"] + 1 for r in rows])
    colors = [_STATUS_COLOR.get(r["status"], "k") for r in rows]
    time_ax.bar(cycles, [r["cycle_time_s"] for r in rows], color=colors)
    counts = {s: sum(r["status"] == s for r in rows) for s in _STATUS_COLOR}
    time_ax.legend(
        handles=[
            Patch(color=c, label=f"{s.replace('_', '-')} ({counts[s]})") for s, c in _STATUS_COLOR.items() if counts[s]
        ],
        fontsize=8,
        ncols=3,
        loc="lower right",
    )
    time_ax.set_ylabel("cycle time (s)")
    ran = [r for r in rows if r["status"] != "skipped"]
    c_ran = np.array([r["cycle"] + 1 for r in ran])
    for key, label, style in (
        ("mean_error_half0_m", "pile -> truck", "o-"),
        ("mean_error_half1_m", "truck -> pile", "s-"),
        ("max_error_m", "max", "^:"),
    ):
        error_ax.plot(c_ran, [_num(r[key]) for r in ran], style, markersize=3, label=label)
    error_ax.set_ylabel("tracking error (m)")
    error_ax.legend(fontsize=8, ncols=3)
    energy_ax.bar(c_ran - 0.2, [_num(r["traction_work_kj"]) for r in ran], width=0.4, label="traction work")
    energy_ax.bar(c_ran + 0.2, [_num(r["braking_work_kj"]) for r in ran], width=0.4, label="braking work")
    energy_ax.set_ylabel("energy per cycle (kJ)")
    energy_ax.set_xlabel("cycle")
    energy_ax.legend(fontsize=8)
    for ax in (time_ax, error_ax, energy_ax):
        ax.grid(alpha=0.3)
        ax.set_xlim(0.3, max(len(rows), 1) + 0.7)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    # The site without the file's truck and poses: the trucks are drawn where they stood.
    fixed = dataclasses.replace(scenario, obstacles=[o for o in scenario.obstacles if o.name != TRUCK])
    plot_site(fixed, ax=site_ax, poses=False, labels=True, alpha=0.35, collision_model=collision_model)
    for r in rows:  # each cycle's truck where it stood
        placed = _placed(scenario, TruckPose(r["truck_x"], r["truck_y"], r["truck_yaw"]))
        if placed is not None:
            rect = next(o for o in placed.rectangles() if o.name == TRUCK)
            site_ax.add_patch(
                Polygon(
                    rect.corners(),
                    closed=True,
                    fill=False,
                    linewidth=0.6,
                    edgecolor=_STATUS_COLOR.get(r["status"], "k"),
                    alpha=0.6,
                )
            )
    for _cycle, xy in sorted(paths.items()):
        site_ax.plot(xy[:, 1], xy[:, 2], linewidth=0.8, alpha=0.6)
    site_ax.set_aspect("equal")
    site_ax.autoscale_view()
    site_ax.set_title(f"{len(paths)} driven paths (rear axle), the trucks where they stood")
    done = sum(r["status"] == "completed" for r in rows)
    fig.suptitle(f"shift on '{scenario.name}': {done} of {len(rows)} cycles done")
    if save:
        fig.savefig(Path(into or out) / FIGURE_NAME, dpi=110)
    return fig


def _num(v) -> float:
    return math.nan if v is None else float(v)


def _placed(scenario, pose: TruckPose):
    try:
        return place_truck(scenario, pose)
    except ValueError:
        return None


def shift_html(out: Path, scenario, path) -> Path:
    """The shift in ``out`` as an offline Meshcat page (:func:`~wl_drake.viz.shift_recording.record_shift_html`)."""
    out = Path(out)
    paths = read_paths(out / PATHS_NAME)
    views = []
    for r in read_rows(out / CYCLES_NAME):
        placed = _placed(scenario, TruckPose(r["truck_x"], r["truck_y"], r["truck_yaw"]))
        if placed is None:
            continue
        truck = next(o for o in placed.rectangles() if o.name == TRUCK)
        views.append(CycleView(float(r["t_start_s"]), truck, paths.get(r["cycle"], np.zeros((0, 5)))))
    return record_shift_html(scenario, views, path)
