"""Figures of closed-loop runs against the plan (paper Sec. 5, Figs. 5-7).

- :func:`plot_tracking` - one half of the cycle: plan vs driven rear-axle paths;
- :func:`plot_tracking_error` - rear-axle tracking error over time;
- :func:`plot_angles` - heading or articulation over time;
- :func:`tracking_figure` - Fig. 5: xy of each half and the tracking error;
- :func:`angles_figure` - Fig. 6: heading and articulation angles;
- :func:`commands_figure` - Fig. 7: a tracker's commands vs plant response;
- :func:`run_figures` - what ``wl-drake run`` saves for one run.

Several runs are drawn in the paper's order (:func:`wl_drake.control.ordered`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from wl_drake.analysis.metrics import tracking_errors
from wl_drake.analysis.report.artists import Artists, _new_axes
from wl_drake.analysis.report.plans import plot_site
from wl_drake.control import controller_label, ordered
from wl_drake.planning import Plan
from wl_drake.viz import HALF_LABELS, controller_color

PLAN_COLOR = "0.15"
"""Colour of the plan in the tracking figures."""


def _half_mask(t: np.ndarray, plan: Plan, half: int) -> np.ndarray:
    """Samples of one half by the clock; both halves include the switching instant."""
    T = plan.half_end(0)
    if half == 0:
        return t <= T + 1e-9
    return t >= T - 1e-9


def _half_markers(ax: Axes, plan: Plan) -> list:
    """Dotted vertical lines at the unloading and loading instants (the ends of the halves)."""
    return [ax.axvline(plan.half_end(k), color="0.5", ls=":", lw=1.0) for k in (0, 1)]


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


def plot_tracking(
    result,
    plan: Plan,
    *,
    half: int = 0,
    ax: Axes | None = None,
    controller: str = "lpv",
    show_plan: bool = True,
    zorder: float = 6.0,
) -> Artists:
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
    art.lines += ax.plot(
        result.x[m, 0],
        result.x[m, 1],
        color=controller_color(controller),
        lw=1.8,
        label=controller_label(controller),
        zorder=zorder,
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x_r$ (m)")
    ax.set_ylabel("$y_r$ (m)")
    ax.grid(True, alpha=0.3)
    return art


def plot_tracking_error(plan: Plan, results: Mapping[str, object], *, ax: Axes | None = None) -> Artists:
    """Rear-axle tracking error (distance to the planned path of the current half) vs time."""
    ax = _new_axes(ax, figsize=(8.0, 3.5))
    art = Artists(ax)
    for name in ordered(results):
        r = results[name]
        e_r, _ = tracking_errors(r.t, r.x, plan)
        art.lines += ax.plot(
            r.t,
            e_r,
            color=controller_color(name),
            lw=1.4,
            label=f"{controller_label(name)} (mean {np.mean(e_r):.3f} m)",
        )
    art.lines += _half_markers(ax, plan)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rear-axle tracking error (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8.5, loc="upper right")
    return art


def tracking_figure(plan: Plan, results: Mapping[str, object], scenario) -> Figure:
    """Paper Fig. 5: (a) xy of the first half, (b) of the second, (c) tracking error vs time.

    ``results`` maps tracker names ('nl', 'lpv', 'lti') to :class:`~wl_drake.sim.RunResult`\\ s.
    """
    fig = Figure(figsize=(12.0, 9.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(1.6, 1.0))
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])]
    names = ordered(results)
    for half, ax in enumerate(axes[:2]):
        site = plot_site(scenario, ax=ax, poses=False, alpha=0.45, collision_model=plan.collision_model)
        pts = [plan.halves[half].x[:, :2]]
        for j, name in enumerate(names):
            # Earlier trackers (NL, LPV) on top of later ones (LTI), which stray furthest.
            plot_tracking(
                results[name], plan, half=half, ax=ax, controller=name, show_plan=(j == 0), zorder=7.0 - 0.1 * j
            )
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
        ax.set_title(
            f"({'ab'[half]}) {HALF_LABELS[half % 2]}, t = {plan.half_start(half):g}-{plan.half_end(half):g} s",
            fontsize=10,
        )
        ax.legend(fontsize=8.5, loc="best")
    plot_tracking_error(plan, results, ax=axes[2])
    axes[2].set_title("(c) rear-axle tracking error", fontsize=10)
    fig.suptitle(f"Position tracking, scenario '{scenario.name}'")
    return fig


def plot_angles(
    plan: Plan, results: Mapping[str, object], *, which: str = "heading", ax: Axes | None = None
) -> Artists:
    """Heading (``which='heading'``) or articulation angle vs time, plan and each tracker (deg).

    The plan is the reference the trackers were given (``x_ref`` of the first result).
    Headings are unwrapped so that a turn through +-pi stays continuous.
    """
    ax = _new_axes(ax, figsize=(8.0, 3.5))
    art = Artists(ax)
    col = {"heading": 2, "articulation": 3}[which]
    names = ordered(results)

    def angle(x):
        a = x[:, col]
        return np.degrees(np.unwrap(a) if col == 2 else a)

    if names:
        first = results[names[0]]
        art.lines += ax.plot(
            first.t, angle(first.x_ref), color=PLAN_COLOR, lw=1.6, ls=(0, (5, 2)), label="plan", zorder=5
        )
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
    fig.suptitle(
        f"Heading and articulation tracking (unloading at t = {plan.half_end(0):g} s, "
        f"back at the pile at {plan.end_time:g} s)"
    )
    return fig


def articulation_rate(t: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Articulation-rate response (rad/s): central finite difference of the logged gamma."""
    if len(t) < 2:
        return np.zeros_like(np.asarray(gamma, dtype=float))
    return np.gradient(np.asarray(gamma, dtype=float), np.asarray(t, dtype=float))


def _cycle_inputs(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """Plan time over the whole cycle and inputs u, both halves back to back."""
    t = np.concatenate([h.t + plan.half_start(k) for k, h in enumerate(plan.halves)])
    u = np.concatenate([h.u for h in plan.halves])
    return t, u


def commands_figure(result, plan: Plan, *, controller: str = "lpv") -> Figure:
    """Paper Fig. 7: the tracker's commands vs the plant's response, with the planned inputs.

    (a) speed command v_ref vs true speed; (b) articulation-rate command vs the
    response (finite difference of the logged gamma). Commands are held between
    tracker steps, so they are drawn as steps.
    """
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    ax_v, ax_g = fig.subplots(2, 1, sharex=True)
    p = plan.vehicle_params()
    t_plan, u_plan = _cycle_inputs(plan)
    color = controller_color(controller)
    label = controller_label(controller)
    ax_v.plot(t_plan, u_plan[:, 0], color="0.55", lw=1.2, drawstyle="steps-post", label="plan v")
    ax_v.plot(
        result.t, result.u_cmd[:, 0], color=color, lw=1.4, drawstyle="steps-post", label=f"{label} command $v_{{ref}}$"
    )
    ax_v.plot(result.t, result.speed, color="k", lw=1.2, ls=(0, (4, 1.5)), label="plant speed")
    ax_g.plot(t_plan, u_plan[:, 1], color="0.55", lw=1.2, drawstyle="steps-post", label="plan $\\dot\\gamma$")
    ax_g.plot(
        result.t,
        result.u_cmd[:, 1],
        color=color,
        lw=1.4,
        drawstyle="steps-post",
        label=f"{label} command $\\dot\\gamma$",
    )
    ax_g.plot(
        result.t,
        articulation_rate(result.t, result.x[:, 3]),
        color="k",
        lw=1.2,
        ls=(0, (4, 1.5)),
        label="plant $\\dot\\gamma$ (finite difference)",
    )
    for ax, bound in ((ax_v, p.v_max), (ax_g, p.gdot_max)):
        for s in (-1, 1):
            ax.axhline(s * bound, color="0.5", ls=":", lw=1.0)
        _half_markers(ax, plan)
        ax.grid(True, alpha=0.3)
        # Beside the axes, not on them: the commands fill the whole cycle.
        ax.legend(fontsize=8.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))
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
