"""Figures of the site and the planned cycle (the README's plan figure).

- :func:`plot_site` - obstacles, their safety margins, loading and unloading poses;
- :func:`plot_plan` - site, both planned halves, vehicle outlines, cusps;
- :func:`plot_inputs` - planned v and gdot over the cycle;
- :func:`plan_figure` - the planned cycle with its inputs.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrow, Patch, Polygon

from wl_drake.analysis.report.artists import Artists, _new_axes
from wl_drake.model import FRAMES, axle_points, part_polygons
from wl_drake.planning import Plan, cusp_indices
from wl_drake.viz import HALF_COLORS, HALF_LABELS, obstacle_color, rounded_rectangle

OUTLINE_EVERY = 20
"""Knot spacing of the vehicle outlines drawn along the plan."""


def _direction_segments(direction: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs (start, stop_inclusive, sign) of equal direction; runs share their end knot."""
    direction = np.asarray(direction)
    runs, start = [], 0
    for i in range(1, len(direction) + 1):
        if i == len(direction) or direction[i] != direction[start]:
            runs.append((start, min(i, len(direction) - 1), int(direction[start])))
            start = i
    return runs


def margin_of(scenario, collision_model: str = "points") -> tuple[float, str]:
    """The distance (m) a plan of ``collision_model`` keeps from the obstacles, and its legend label."""
    if collision_model == "outline":
        d = scenario.outline_safety_distance
        return d, f"outline distance {d:g} m (frames)"
    return scenario.safety_distance, f"safety margin {scenario.safety_distance:g} m (axles)"


def plot_site(
    scenario, *, ax: Axes, poses: bool = True, labels: bool = True, alpha: float = 1.0, collision_model: str = "points"
) -> Artists:
    """Obstacles (filled, named), their safety margins (dashed) and the two poses.

    The margin is the set within the collision model's distance of the rectangle: ``points`` (the
    paper's), ``safety_distance``, which the rear axle, joint and front axle stay out of (the body outline
    may enter it); ``outline``, ``outline_safety_distance``, which the machine's frames stay out of.
    """
    art = Artists(ax)
    distance, _ = margin_of(scenario, collision_model)
    for obstacle, rect in zip(scenario.obstacles, scenario.rectangles()):
        color = obstacle_color(obstacle.name)
        margin = rounded_rectangle(rect, distance)
        art.patches.append(
            ax.add_patch(
                Polygon(margin, closed=True, fill=False, ec=color, ls=(0, (4, 3)), lw=1.2, alpha=alpha, zorder=1)
            )
        )
        art.patches.append(
            ax.add_patch(
                Polygon(rect.corners(), closed=True, fc=color, ec="0.25", lw=1.0, alpha=0.85 * alpha, zorder=2)
            )
        )
        if labels and min(rect.size) >= 2.0:
            art.texts.append(
                ax.text(
                    *rect.center,
                    obstacle.name,
                    ha="center",
                    va="center",
                    fontsize=11,
                    fontweight="bold",
                    color="white",
                    zorder=3,
                    clip_on=True,
                )
            )
        elif labels:  # too small to hold its name: write it above the margin
            top = (rect.center[0], margin[:, 1].max() + 0.3)
            art.texts.append(
                ax.text(
                    *top,
                    obstacle.name,
                    ha="center",
                    va="bottom",
                    fontsize=10,
                    fontweight="bold",
                    color="0.25",
                    zorder=3,
                    clip_on=True,
                )
            )
    if poses:
        p = scenario.vehicle
        for name, pose, yoff in (
            ("loading pose", scenario.loading_pose, -1),
            ("unloading pose", scenario.unloading_pose, 1),
        ):
            pose = np.asarray(pose, dtype=float)
            # Light fill and a firm edge, below the paths, so the paths stay visible through it.
            parts = part_polygons(pose, p)
            for body in (parts[name] for name in FRAMES):
                art.patches.append(
                    ax.add_patch(Polygon(body, closed=True, fc=(0.85, 0.85, 0.85, 0.35), ec="0.15", lw=1.3, zorder=2.5))
                )
            art.patches.append(
                ax.add_patch(
                    Polygon(parts["bucket"], closed=True, fc=(0.4, 0.4, 0.4, 0.5), ec="0.15", lw=1.1, zorder=2.5)
                )
            )
            c, s = np.cos(pose[2]), np.sin(pose[2])
            art.patches.append(
                ax.add_patch(
                    FancyArrow(
                        pose[0],
                        pose[1],
                        1.2 * c,
                        1.2 * s,
                        width=0.12,
                        head_width=0.45,
                        head_length=0.4,
                        length_includes_head=True,
                        color="k",
                        zorder=6,
                    )
                )
            )
            # Label beside the machine, on its left (+n) for one pose and right for the other.
            n = np.array([-s, c]) * yoff
            anchor = pose[:2] + 0.5 * p.L_r * np.array([c, s]) + (0.5 * p.width + 0.6) * n
            art.texts.append(
                ax.text(
                    *anchor,
                    name,
                    ha="center",
                    va="center",
                    fontsize=9,
                    zorder=7,
                    rotation=0,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", alpha=0.85),
                )
            )
    return art


def _plot_vehicle(ax: Axes, x, p, color, alpha) -> list:
    patches = []
    parts = part_polygons(x, p)
    for body in (parts[name] for name in FRAMES):
        patches.append(ax.add_patch(Polygon(body, closed=True, fc=color, ec=color, lw=1.0, alpha=alpha, zorder=3)))
    patches.append(
        ax.add_patch(
            Polygon(parts["bucket"], closed=True, fc=color, ec=color, lw=1.0, alpha=min(1.0, 2 * alpha), zorder=3)
        )
    )
    return patches


def plot_plan(
    scenario,
    plan: Plan,
    *,
    ax: Axes | None = None,
    outline_every: int = OUTLINE_EVERY,
    front_axle: bool = True,
    title: bool = True,
) -> Artists:
    """The site and both planned halves.

    Rear-axle paths in one colour per half (solid forward, dashed reverse), the
    front-axle paths thin, the two-body outline and bucket every ``outline_every``
    knots, cusps marked with a cross. Equal aspect, legend, title with scenario name
    and the costs of the halves.
    """
    ax = _new_axes(ax, figsize=(8.0, 8.0))
    p = plan.vehicle_params()
    art = plot_site(scenario, ax=ax, collision_model=plan.collision_model)
    for k, half in enumerate(plan.halves):
        color = HALF_COLORS[k % len(HALF_COLORS)]
        rear, _, front = axle_points(half.x, p)
        # Outlines between the poses only: plot_site draws the poses themselves.
        for i in range(outline_every, half.N, outline_every):
            art.patches += _plot_vehicle(ax, half.x[i], p, color, alpha=0.18)
        if front_axle:
            art.lines += ax.plot(front[:, 0], front[:, 1], color=color, lw=1.1, alpha=0.8, ls=":", zorder=4)
        # The return half retraces much of the outbound one; drawing the first wide and the
        # second narrow on top keeps both visible where they coincide.
        lw = 4.2 if k == 0 else 1.8
        for a, b, sign in _direction_segments(half.direction):
            art.lines += ax.plot(
                rear[a : b + 1, 0],
                rear[a : b + 1, 1],
                color=color,
                lw=lw,
                ls="-" if sign > 0 else (0, (5, 2.5)),
                zorder=5,
                solid_capstyle="round",
            )
        for i in cusp_indices(half.u[:, 0]):
            art.lines += ax.plot(*rear[i], marker="X", ms=10, mfc=color, mec="k", mew=1.0, ls="none", zorder=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    handles = [
        Line2D([], [], color=HALF_COLORS[k % 2], lw=4.2 if k == 0 else 1.8, label=f"{HALF_LABELS[k % 2]} (rear axle)")
        for k in range(len(plan.halves))
    ]
    handles += [
        Line2D([], [], color="0.3", lw=1.8, label="forward"),
        Line2D([], [], color="0.3", lw=1.8, ls=(0, (5, 2.5)), label="reverse"),
    ]
    if front_axle:
        handles.append(Line2D([], [], color="0.3", lw=0.9, ls=":", label="front axle"))
    handles += [
        Line2D([], [], marker="X", ms=9, mfc="0.6", mec="k", ls="none", label="cusp"),
        Patch(fc="none", ec="0.4", ls=(0, (4, 3)), label=margin_of(scenario, plan.collision_model)[1]),
        Patch(fc="0.6", alpha=0.35, ec="none", label=f"vehicle every {outline_every * plan.Ts:g} s"),
    ]
    ax.legend(handles=handles, loc="best", fontsize=8.5, framealpha=0.9)
    if title:
        costs = ", ".join(f"{h.cost:.1f}" for h in plan.halves)
        ax.set_title(f"Scenario '{scenario.name}': planned loading cycle (costs {costs})")
    return art


def plot_inputs(plan: Plan, *, axes: tuple[Axes, Axes]) -> Artists:
    """Planned v and gdot over the whole cycle (halves back to back), with their bounds."""
    ax_v, ax_g = axes
    art = Artists(ax_v)
    p = plan.vehicle_params()
    for k, half in enumerate(plan.halves):
        t = half.t + plan.half_start(k)
        color = HALF_COLORS[k % len(HALF_COLORS)]
        art.lines += ax_v.plot(t, half.u[:, 0], color=color, drawstyle="steps-post", lw=1.5, label=HALF_LABELS[k % 2])
        art.lines += ax_g.plot(t, half.u[:, 1], color=color, drawstyle="steps-post", lw=1.5)
        for i in cusp_indices(half.u[:, 0]):
            art.lines += ax_v.plot(t[i], half.u[i, 0], marker="X", ms=7, mfc=color, mec="k", ls="none")
    for ax, bound in ((ax_v, p.v_max), (ax_g, p.gdot_max)):
        for b in (-bound, bound):
            art.lines.append(ax.axhline(b, color="0.5", ls=":", lw=1.0))
        art.lines.append(ax.axhline(0.0, color="0.7", lw=0.6))
        ax.grid(True, alpha=0.3)
    ax_v.set_ylabel("v (m/s)")
    ax_g.set_ylabel("$\\dot\\gamma$ (rad/s)")
    ax_g.set_xlabel("t (s)")
    ax_v.set_title("planned inputs", fontsize=10)
    ax_v.legend(fontsize=8, loc="upper right")
    return art


def plan_figure(scenario, plan: Plan) -> Figure:
    """The planned cycle: site and paths (large), planned v and gdot (small panels)."""
    fig = Figure(figsize=(12.0, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.35, 1.0))
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_v = fig.add_subplot(grid[0, 1])
    ax_g = fig.add_subplot(grid[1, 1], sharex=ax_v)
    plot_plan(scenario, plan, ax=ax_xy, title=False)
    plot_inputs(plan, axes=(ax_v, ax_g))
    costs = " + ".join(f"{h.cost:.1f}" for h in plan.halves)
    solvers = ", ".join(sorted({h.solver for h in plan.halves if h.solver}))
    clear = min(h.min_clearance_m for h in plan.halves)
    if plan.collision_model == "outline":  # what the plan kept first, the paper's axle points beside it
        frames = min(h.min_frame_clearance_m for h in plan.halves)
        clearance = f"min frame clearance {frames:.2f} m (outline), axle points {clear:.2f} m"
    else:
        clearance = f"min axle clearance {clear:.2f} m"
    knots = f"N = {plan.N}" if plan.timing != "free" else "N = " + " + ".join(str(h.N) for h in plan.halves)
    fig.suptitle(
        f"Scenario '{scenario.name}': planned loading cycle, cost {costs}"
        f"{f' ({solvers})' if solvers else ''}, {knots}, Ts = {plan.Ts:g} s\n{clearance}"
    )
    return fig
