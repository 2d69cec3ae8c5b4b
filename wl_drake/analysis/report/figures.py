"""Figures of the plan and of closed-loop runs (paper Sec. 5, Figs. 5-8).

Pure plotting: every function draws on :class:`matplotlib.figure.Figure` objects it
creates itself (or on axes it is given) and returns them; nothing touches
``matplotlib.pyplot``, so no GUI backend is ever selected and nothing is shown. Save a
figure with ``fig.savefig(path)``.

Axes-level functions (draw on ``ax``, return :class:`Artists`):

- :func:`plot_site` - obstacles, their safety margins, loading and unloading poses;
- :func:`plot_plan` - site, both planned halves, vehicle outlines, cusps;
- :func:`plot_tracking` - one half of the cycle: plan vs driven rear-axle paths;
- :func:`plot_tracking_error` - rear-axle tracking error over time;
- :func:`plot_angles` - heading or articulation over time.

Figure-level functions (return a ``Figure``):

- :func:`plan_figure` - the planned cycle with its inputs (README figure);
- :func:`tracking_figure` - Fig. 5: xy of each half and the tracking error;
- :func:`angles_figure` - Fig. 6: heading and articulation angles;
- :func:`commands_figure` - Fig. 7: LPV-MPC commands vs plant response;
- :func:`burden_figure` - Fig. 8: per-step computation time vs horizon;
- :func:`run_figures` - what ``wl-drake run`` saves for one run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrow, Patch, Polygon
from matplotlib.ticker import FuncFormatter

from wl_drake.analysis.metrics import tracking_errors
from wl_drake.model import Rectangle, axle_points, vehicle_polygons
from wl_drake.planning import MOVING_SPEED, Plan

CONTROLLER_LABELS = {"nl": "NL-MPC", "lpv": "LPV-MPC", "lti": "LTI-MPC"}
"""Display names of the trackers, as in the paper."""

CONTROLLER_COLORS = {"nl": "#2ca02c", "lpv": "#1f77b4", "lti": "#d62728"}
"""One colour per tracker, the same in every figure."""

CONTROLLER_ORDER = ("nl", "lpv", "lti")
"""Order of the trackers in legends (the paper's)."""

HALF_COLORS = ("#1f77b4", "#ff7f0e")
"""Colours of the planned halves (pile -> truck, truck -> pile) in the plan figure."""

HALF_LABELS = ("pile \u2192 truck", "truck \u2192 pile")

PLAN_COLOR = "0.15"
"""Colour of the plan in the tracking figures."""

OBSTACLE_COLORS = {"pile": "#b08d57", "truck": "#7f8c99", "rock": "#8c7b70"}
"""Fill colours of obstacles by name; others take OBSTACLE_DEFAULT_COLOR."""
OBSTACLE_DEFAULT_COLOR = "#9a9a9a"

BUCKET_DEPTH = 1.2
"""Drawn bucket depth beyond the front body (m); the bucket then reaches ~2.2 m ahead of
the front axle. Drawing only: the bucket is not part of the footprint (see VehicleParams)."""
BUCKET_EXTRA_WIDTH = 0.2
"""Drawn bucket width beyond the body width (m)."""

OUTLINE_EVERY = 20
"""Knot spacing of the vehicle outlines drawn along the plan."""


@dataclass
class Artists:
    """What an axes-level plotting function drew, so callers can restyle or test it."""

    ax: Axes
    lines: list = field(default_factory=list)
    patches: list = field(default_factory=list)
    texts: list = field(default_factory=list)

    @property
    def figure(self) -> Figure:
        return self.ax.figure

    def extend(self, other: "Artists") -> "Artists":
        self.lines += other.lines
        self.patches += other.patches
        self.texts += other.texts
        return self


def controller_label(name: str) -> str:
    """'lpv' -> 'LPV-MPC'; unknown names are shown as given."""
    return CONTROLLER_LABELS.get(name, name)


def controller_color(name: str) -> str:
    """The tracker's colour; unknown names get a fixed colour from their name."""
    if name in CONTROLLER_COLORS:
        return CONTROLLER_COLORS[name]
    others = ("#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
    return others[sum(map(ord, name)) % len(others)]


def _ordered(names) -> list[str]:
    names = list(names)
    known = [n for n in CONTROLLER_ORDER if n in names]
    return known + [n for n in names if n not in known]


def _new_axes(ax: Axes | None, figsize=(7.0, 6.0)) -> Axes:
    if ax is not None:
        return ax
    return Figure(figsize=figsize, layout="constrained").add_subplot()


# ---------------------------------------------------------------------------
# Geometry helpers
# ---------------------------------------------------------------------------


def rounded_rectangle(rect: Rectangle, margin: float, points_per_corner: int = 12) -> np.ndarray:
    """Outline (M, 2) of ``rect`` grown by ``margin``: the set at distance <= margin.

    That is the Minkowski sum of the rectangle and a disc: straight edges moved out by
    ``margin`` joined by quarter circles about the corners; the boundary is where the
    signed distance of :mod:`wl_drake.model.geometry` equals ``margin``.
    """
    hx, hy = rect.half_extents
    local = []
    for k, (cx, cy) in enumerate(((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))):
        a = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, points_per_corner)
        local.append(np.stack([cx + margin * np.cos(a), cy + margin * np.sin(a)], axis=1))
    local = np.concatenate(local)
    return local @ rect.rotation.T + np.asarray(rect.center, dtype=float)


def bucket_polygon(x, p) -> np.ndarray:
    """The bucket (4, 2) as a rectangle ahead of the front body of rear-axle state ``x``."""
    x_r, y_r, theta, gamma = np.asarray(x, dtype=float)
    e_r = np.array([np.cos(theta), np.sin(theta)])
    e_f = np.array([np.cos(theta + gamma), np.sin(theta + gamma)])
    n_f = np.array([-e_f[1], e_f[0]])
    nose = np.array([x_r, y_r]) + p.L_r * e_r + (p.L_f + p.front_overhang) * e_f
    lip = nose + BUCKET_DEPTH * e_f
    hw = 0.5 * (p.width + BUCKET_EXTRA_WIDTH)
    return np.array([nose + hw * n_f, lip + hw * n_f, lip - hw * n_f, nose - hw * n_f])


def cusp_indices(v: np.ndarray, threshold: float = MOVING_SPEED) -> list[int]:
    """Knots where the driving direction reverses.

    A reversal is a sign change of v between consecutive knots with |v| >= threshold
    (as :func:`wl_drake.plan.cusp_count` counts them); the cusp is the slowest knot
    between the two.
    """
    v = np.asarray(v, dtype=float)
    moving = np.flatnonzero(np.abs(v) >= threshold)
    out = []
    for a, b in zip(moving[:-1], moving[1:]):
        if np.sign(v[a]) != np.sign(v[b]):
            out.append(int(a + np.argmin(np.abs(v[a : b + 1]))))
    return out


def _direction_segments(direction: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs (start, stop_inclusive, sign) of equal direction; runs share their end knot."""
    direction = np.asarray(direction)
    runs, start = [], 0
    for i in range(1, len(direction) + 1):
        if i == len(direction) or direction[i] != direction[start]:
            runs.append((start, min(i, len(direction) - 1), int(direction[start])))
            start = i
    return runs


def _cycle_inputs(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """Plan time over the whole cycle and inputs u, both halves back to back."""
    t = np.concatenate([h.t + k * plan.half_duration for k, h in enumerate(plan.halves)])
    u = np.concatenate([h.u for h in plan.halves])
    return t, u


# ---------------------------------------------------------------------------
# Site and plan
# ---------------------------------------------------------------------------


def plot_site(scenario, *, ax: Axes, poses: bool = True, labels: bool = True, alpha: float = 1.0) -> Artists:
    """Obstacles (filled, named), their safety margins (dashed) and the two poses.

    The margin is the set within ``safety_distance`` of the rectangle, which the rear
    axle, joint and front axle must stay out of (the planner's clearance constraint);
    the body outline may enter it.
    """
    art = Artists(ax)
    for obstacle, rect in zip(scenario.obstacles, scenario.rectangles()):
        color = OBSTACLE_COLORS.get(obstacle.name, OBSTACLE_DEFAULT_COLOR)
        margin = rounded_rectangle(rect, scenario.safety_distance)
        art.patches.append(ax.add_patch(Polygon(margin, closed=True, fill=False, ec=color, ls=(0, (4, 3)),
                                                lw=1.2, alpha=alpha, zorder=1)))
        art.patches.append(ax.add_patch(Polygon(rect.corners(), closed=True, fc=color, ec="0.25", lw=1.0,
                                                alpha=0.85 * alpha, zorder=2)))
        if labels and min(rect.size) >= 2.0:
            art.texts.append(ax.text(*rect.center, obstacle.name, ha="center", va="center", fontsize=11,
                                     fontweight="bold", color="white", zorder=3, clip_on=True))
        elif labels:  # too small to hold its name: write it above the margin
            top = (rect.center[0], margin[:, 1].max() + 0.3)
            art.texts.append(ax.text(*top, obstacle.name, ha="center", va="bottom", fontsize=10,
                                     fontweight="bold", color="0.25", zorder=3, clip_on=True))
    if poses:
        p = scenario.vehicle
        for name, pose, yoff in (("loading pose", scenario.loading_pose, -1),
                                 ("unloading pose", scenario.unloading_pose, 1)):
            pose = np.asarray(pose, dtype=float)
            # Light fill and a firm edge, below the paths, so the paths stay visible through it.
            for body in vehicle_polygons(pose, p):
                art.patches.append(ax.add_patch(Polygon(body, closed=True, fc=(0.85, 0.85, 0.85, 0.35), ec="0.15",
                                                        lw=1.3, zorder=2.5)))
            art.patches.append(ax.add_patch(Polygon(bucket_polygon(pose, p), closed=True, fc=(0.4, 0.4, 0.4, 0.5),
                                                    ec="0.15", lw=1.1, zorder=2.5)))
            c, s = np.cos(pose[2]), np.sin(pose[2])
            art.patches.append(ax.add_patch(FancyArrow(pose[0], pose[1], 1.2 * c, 1.2 * s, width=0.12,
                                                       head_width=0.45, head_length=0.4, length_includes_head=True,
                                                       color="k", zorder=6)))
            # Label beside the machine, on its left (+n) for one pose and right for the other.
            n = np.array([-s, c]) * yoff
            anchor = pose[:2] + 0.5 * p.L_r * np.array([c, s]) + (0.5 * p.width + 0.6) * n
            art.texts.append(ax.text(*anchor, name, ha="center", va="center", fontsize=9, zorder=7,
                                     rotation=0, bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6",
                                                           alpha=0.85)))
    return art


def _plot_vehicle(ax: Axes, x, p, color, alpha) -> list:
    patches = []
    for body in vehicle_polygons(x, p):
        patches.append(ax.add_patch(Polygon(body, closed=True, fc=color, ec=color, lw=1.0, alpha=alpha, zorder=3)))
    patches.append(ax.add_patch(Polygon(bucket_polygon(x, p), closed=True, fc=color, ec=color, lw=1.0,
                                        alpha=min(1.0, 2 * alpha), zorder=3)))
    return patches


def plot_plan(scenario, plan: Plan, *, ax: Axes | None = None, outline_every: int = OUTLINE_EVERY,
              front_axle: bool = True, title: bool = True) -> Artists:
    """The site and both planned halves.

    Rear-axle paths in one colour per half (solid forward, dashed reverse), the
    front-axle paths thin, the two-body outline and bucket every ``outline_every``
    knots, cusps marked with a cross. Equal aspect, legend, title with scenario name
    and the costs of the halves.
    """
    ax = _new_axes(ax, figsize=(8.0, 8.0))
    p = plan.vehicle_params()
    art = plot_site(scenario, ax=ax)
    for k, half in enumerate(plan.halves):
        color = HALF_COLORS[k % len(HALF_COLORS)]
        rear, _, front = axle_points(half.x, p)
        # Outlines between the poses (plot_site draws the poses themselves).
        for i in range(outline_every, half.N, outline_every):
            art.patches += _plot_vehicle(ax, half.x[i], p, color, alpha=0.18)
        if front_axle:
            art.lines += ax.plot(front[:, 0], front[:, 1], color=color, lw=1.1, alpha=0.8, ls=":", zorder=4)
        # The return half retraces much of the outbound one; drawing the first wide and the
        # second narrow on top keeps both visible where they coincide.
        lw = 4.2 if k == 0 else 1.8
        for a, b, sign in _direction_segments(half.direction):
            art.lines += ax.plot(rear[a : b + 1, 0], rear[a : b + 1, 1], color=color, lw=lw,
                                 ls="-" if sign > 0 else (0, (5, 2.5)), zorder=5, solid_capstyle="round")
        for i in cusp_indices(half.u[:, 0]):
            art.lines += ax.plot(*rear[i], marker="X", ms=10, mfc=color, mec="k", mew=1.0, ls="none", zorder=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    handles = [Line2D([], [], color=HALF_COLORS[k % 2], lw=4.2 if k == 0 else 1.8,
                      label=f"{HALF_LABELS[k % 2]} (rear axle)")
               for k in range(len(plan.halves))]
    handles += [
        Line2D([], [], color="0.3", lw=1.8, label="forward"),
        Line2D([], [], color="0.3", lw=1.8, ls=(0, (5, 2.5)), label="reverse"),
    ]
    if front_axle:
        handles.append(Line2D([], [], color="0.3", lw=0.9, ls=":", label="front axle"))
    handles += [
        Line2D([], [], marker="X", ms=9, mfc="0.6", mec="k", ls="none", label="cusp"),
        Patch(fc="none", ec="0.4", ls=(0, (4, 3)), label=f"safety margin {scenario.safety_distance:g} m (axles)"),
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
        t = half.t + k * plan.half_duration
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
    fig.suptitle(f"Scenario '{scenario.name}': planned loading cycle, cost {costs}"
                 f"{f' ({solvers})' if solvers else ''}, N = {plan.N}, Ts = {plan.Ts:g} s, "
                 f"min axle clearance {clear:.2f} m")
    return fig


# ---------------------------------------------------------------------------
# Closed-loop runs
# ---------------------------------------------------------------------------


def _half_mask(t: np.ndarray, plan: Plan, half: int) -> np.ndarray:
    """Samples of one half by the clock; both halves include the switching instant."""
    T = plan.half_duration
    if half == 0:
        return t <= T + 1e-9
    return t >= T - 1e-9


def plot_tracking(result, plan: Plan, *, half: int = 0, ax: Axes | None = None, controller: str = "lpv",
                  show_plan: bool = True, zorder: float = 6.0) -> Artists:
    """xy of one half (0: pile -> truck, 1: truck -> pile): planned vs driven rear axle.

    The plan is drawn dashed on top of the driven path, so both stay visible.
    """
    ax = _new_axes(ax)
    art = Artists(ax)
    if show_plan:
        xp = plan.halves[half].x
        art.lines += ax.plot(xp[:, 0], xp[:, 1], color=PLAN_COLOR, lw=1.3, ls=(0, (5, 2.5)), label="plan", zorder=8)
        art.lines += ax.plot(xp[0, 0], xp[0, 1], "o", color=PLAN_COLOR, ms=5, zorder=9, label="start")
        art.lines += ax.plot(xp[-1, 0], xp[-1, 1], "s", color=PLAN_COLOR, ms=5, zorder=9, label="goal")
    m = _half_mask(result.t, plan, half)
    art.lines += ax.plot(result.x[m, 0], result.x[m, 1], color=controller_color(controller), lw=1.8,
                         label=controller_label(controller), zorder=zorder)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x_r$ (m)")
    ax.set_ylabel("$y_r$ (m)")
    ax.grid(True, alpha=0.3)
    return art


def plot_tracking_error(plan: Plan, results: Mapping[str, object], *, ax: Axes | None = None) -> Artists:
    """Rear-axle tracking error (distance to the planned path of the current half) vs time."""
    ax = _new_axes(ax, figsize=(8.0, 3.5))
    art = Artists(ax)
    for name in _ordered(results):
        r = results[name]
        e_r, _ = tracking_errors(r.t, r.x, plan)
        art.lines += ax.plot(r.t, e_r, color=controller_color(name), lw=1.4,
                             label=f"{controller_label(name)} (mean {np.mean(e_r):.3f} m)")
    art.lines += _half_markers(ax, plan)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rear-axle tracking error (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8.5, loc="upper right")
    return art


def _half_markers(ax: Axes, plan: Plan) -> list:
    """Dotted vertical lines at the unloading and loading instants (N Ts, 2 N Ts)."""
    return [ax.axvline(k * plan.half_duration, color="0.5", ls=":", lw=1.0) for k in (1, 2)]


def _set_xy_limits(ax: Axes, pts: np.ndarray, pad: float = 2.0, aspect: float = 1.2) -> None:
    """Limits around ``pts`` plus ``pad``, widened to a width/height ratio ``aspect`` so that
    an equal-aspect box fills its grid cell."""
    lo, hi = np.nanmin(pts, axis=0) - pad, np.nanmax(pts, axis=0) + pad
    mid, span = 0.5 * (lo + hi), hi - lo
    if span[0] < aspect * span[1]:
        span[0] = aspect * span[1]
    else:
        span[1] = span[0] / aspect
    ax.set_xlim(mid[0] - 0.5 * span[0], mid[0] + 0.5 * span[0])
    ax.set_ylim(mid[1] - 0.5 * span[1], mid[1] + 0.5 * span[1])


def tracking_figure(plan: Plan, results: Mapping[str, object], scenario) -> Figure:
    """Paper Fig. 5: (a) xy of the first half, (b) of the second, (c) tracking error vs time.

    ``results`` maps tracker names ('nl', 'lpv', 'lti') to :class:`RunResult`s.
    """
    fig = Figure(figsize=(12.0, 9.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(1.6, 1.0))
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])]
    names = _ordered(results)
    for half, ax in enumerate(axes[:2]):
        site = plot_site(scenario, ax=ax, poses=False, alpha=0.45)
        pts = [plan.halves[half].x[:, :2]]
        for j, name in enumerate(names):
            # Earlier trackers (NL, LPV) on top of later ones (LTI), which stray furthest.
            plot_tracking(results[name], plan, half=half, ax=ax, controller=name, show_plan=(j == 0),
                          zorder=7.0 - 0.1 * j)
            pts.append(results[name].x[_half_mask(results[name].t, plan, half), :2])
        if not names:
            xp = plan.halves[half].x
            ax.plot(xp[:, 0], xp[:, 1], color=PLAN_COLOR, lw=1.6, ls=(0, (5, 2)), label="plan")
        _set_xy_limits(ax, np.concatenate(pts))
        ax.set_aspect("equal", adjustable="box")  # keep the chosen limits; the box takes the aspect
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        for text in site.texts:  # a name whose obstacle centre is out of view would show clipped
            tx, ty = text.get_position()
            text.set_visible(bool(x0 + 1 < tx < x1 - 1 and y0 + 0.5 < ty < y1 - 0.5))
        ax.set_title(f"({'ab'[half]}) {HALF_LABELS[half % 2]}, t = {half * plan.half_duration:g}-"
                     f"{(half + 1) * plan.half_duration:g} s", fontsize=10)
        ax.legend(fontsize=8.5, loc="best")
    plot_tracking_error(plan, results, ax=axes[2])
    axes[2].set_title("(c) rear-axle tracking error", fontsize=10)
    fig.suptitle(f"Position tracking, scenario '{scenario.name}'")
    return fig


def plot_angles(plan: Plan, results: Mapping[str, object], *, which: str = "heading",
                ax: Axes | None = None) -> Artists:
    """Heading (``which='heading'``) or articulation angle vs time, plan and each tracker (deg).

    The plan is the reference the trackers were given (``x_ref`` of the first result).
    Headings are unwrapped so that a turn through +-pi stays continuous.
    """
    ax = _new_axes(ax, figsize=(8.0, 3.5))
    art = Artists(ax)
    col = {"heading": 2, "articulation": 3}[which]
    names = _ordered(results)

    def angle(x):
        a = x[:, col]
        return np.degrees(np.unwrap(a) if col == 2 else a)

    if names:
        first = results[names[0]]
        art.lines += ax.plot(first.t, angle(first.x_ref), color=PLAN_COLOR, lw=1.6, ls=(0, (5, 2)),
                             label="plan", zorder=5)
    for name in names:
        r = results[name]
        art.lines += ax.plot(r.t, angle(r.x), color=controller_color(name), lw=1.4, label=controller_label(name))
    if col == 3:
        g = np.degrees(plan.vehicle_params().gamma_max)
        art.lines += [ax.axhline(s * g, color="0.5", ls=":", lw=1.0) for s in (-1, 1)]
    art.lines += _half_markers(ax, plan)
    ax.set_ylabel("heading $\\theta$ (deg)" if col == 2 else "articulation $\\gamma$ (deg)")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    return art


def angles_figure(plan: Plan, results: Mapping[str, object]) -> Figure:
    """Paper Fig. 6: heading and articulation angles vs time, plan vs each tracker."""
    fig = Figure(figsize=(10.0, 6.5), layout="constrained")
    ax_h, ax_g = fig.subplots(2, 1, sharex=True)
    plot_angles(plan, results, which="heading", ax=ax_h)
    plot_angles(plan, results, which="articulation", ax=ax_g)
    ax_h.set_xlabel("")
    ax_h.legend(fontsize=8.5, loc="best")
    ax_h.set_title("(a) rear-body heading", fontsize=10)
    ax_g.set_title("(b) articulation angle", fontsize=10)
    fig.suptitle(f"Heading and articulation tracking (unloading at t = {plan.half_duration:g} s, "
                 f"back at the pile at {2 * plan.half_duration:g} s)")
    return fig


def articulation_rate(t: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Articulation-rate response (rad/s): central finite difference of the logged gamma."""
    if len(t) < 2:
        return np.zeros_like(np.asarray(gamma, dtype=float))
    return np.gradient(np.asarray(gamma, dtype=float), np.asarray(t, dtype=float))


def commands_figure(result, plan: Plan, *, controller: str = "lpv") -> Figure:
    """Paper Fig. 7: the tracker's commands vs the plant's response, with the planned inputs.

    (a) speed command v_ref vs true speed; (b) articulation-rate command vs the
    response (finite difference of the logged gamma). Commands are held between
    tracker steps, so they are drawn as steps.
    """
    fig = Figure(figsize=(10.0, 6.5), layout="constrained")
    ax_v, ax_g = fig.subplots(2, 1, sharex=True)
    p = plan.vehicle_params()
    t_plan, u_plan = _cycle_inputs(plan)
    color = controller_color(controller)
    label = controller_label(controller)
    ax_v.plot(t_plan, u_plan[:, 0], color="0.55", lw=1.2, drawstyle="steps-post", label="plan v")
    ax_v.plot(result.t, result.u_cmd[:, 0], color=color, lw=1.4, drawstyle="steps-post",
              label=f"{label} command $v_{{ref}}$")
    ax_v.plot(result.t, result.speed, color="k", lw=1.2, ls=(0, (4, 1.5)), label="plant speed")
    ax_g.plot(t_plan, u_plan[:, 1], color="0.55", lw=1.2, drawstyle="steps-post", label="plan $\\dot\\gamma$")
    ax_g.plot(result.t, result.u_cmd[:, 1], color=color, lw=1.4, drawstyle="steps-post",
              label=f"{label} command $\\dot\\gamma$")
    ax_g.plot(result.t, articulation_rate(result.t, result.x[:, 3]), color="k", lw=1.2, ls=(0, (4, 1.5)),
              label="plant $\\dot\\gamma$ (finite difference)")
    for ax, bound in ((ax_v, p.v_max), (ax_g, p.gdot_max)):
        for s in (-1, 1):
            ax.axhline(s * bound, color="0.5", ls=":", lw=1.0)
        _half_markers(ax, plan)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8.5, loc="upper right")
    ax_v.set_ylabel("speed (m/s)")
    ax_g.set_ylabel("articulation rate (rad/s)")
    ax_g.set_xlabel("t (s)")
    ax_v.set_title("(a) speed: command vs response", fontsize=10)
    ax_g.set_title("(b) articulation rate: command vs response", fontsize=10)
    fig.suptitle(f"{label} commands vs plant response")
    return fig


def run_figures(result, plan: Plan, scenario, controller_name: str) -> dict[str, Figure]:
    """The figures ``wl-drake run`` saves for one run: 'tracking', 'angles', 'commands'."""
    results = {controller_name: result}
    return {
        "tracking": tracking_figure(plan, results, scenario),
        "angles": angles_figure(plan, results),
        "commands": commands_figure(result, plan, controller=controller_name),
    }


# ---------------------------------------------------------------------------
# Computational burden
# ---------------------------------------------------------------------------


def _stats_at(stats: Mapping, horizon) -> Mapping | None:
    for key in (str(horizon), horizon, int(horizon) if float(horizon).is_integer() else None):
        if key is not None and key in stats:
            return stats[key]
    return None


def burden_figure(burden: Mapping) -> Figure:
    """Paper Fig. 8: median per-step solve time vs horizon, p5-p95 as error bars and band.

    ``burden = {"horizons": [5, 10, ...], "controllers": {"lpv": {"5": {"median_s",
    "p5_s", "p95_s", "max_s", ...}, ...}, ...}}``; horizon keys may be strings or
    ints, missing horizons are skipped. Times are shown in ms on a log axis; maxima
    as small crosses.
    """
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    horizons = sorted(burden.get("horizons", []))
    controllers = burden.get("controllers", {})
    names = _ordered(controllers)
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
        ax.errorbar(h, med, yerr=np.vstack([med - p5, p95 - med]).clip(min=0.0), color=color, marker="o",
                    ms=5, lw=1.6, capsize=4, label=f"{controller_label(name)} (median, p5-p95)")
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
        ax.legend(handles=handles, fontsize=9, loc="upper left")
    ax.set_title("Computational burden of the trackers")
    return fig
