"""Plotting is pure: every figure function returns Figures built without pyplot, with the
panels and curves the paper's Figs. 5-8 have, and they save as PNG. A small synthetic
plan (straight reverse then forward, made with numpy) and synthetic runs stand in for
the planner and the simulation."""

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")  # STYLE rule 11; the module itself never selects a backend

import numpy as np
import pytest
from matplotlib.figure import Figure

from wl_drake import viz
from wl_drake.analysis import report as plotting
from wl_drake.control import controller_label
from wl_drake.model import Rectangle, VehicleParams, part_polygons, signed_distance
from wl_drake.planning import Plan, PlanHalf, cusp_count, cusp_indices, driving_direction
from wl_drake.sim import RunResult
from wl_drake.site import load_scenario

pytestmark = pytest.mark.unit

N, TS = 20, 0.5


def _half(name: str, x0: np.ndarray) -> PlanHalf:
    """Straight along the heading: reverse for the first half of the knots, then forward."""
    s = np.sin(np.linspace(0.0, 2.0 * np.pi, N + 1))
    v = -1.0 * s  # negative first: reverse, then forward
    v[0] = v[-1] = 0.0
    gdot = np.zeros(N + 1)
    x = np.zeros((N + 1, 4))
    x[0] = x0
    for i in range(N):  # eq. (3) with gamma = 0: the rear axle moves along its heading
        x[i + 1] = x[i] + TS * np.array([v[i] * np.cos(x[i, 2]), v[i] * np.sin(x[i, 2]), 0.0, 0.0])
    return PlanHalf(
        name=name,
        t=TS * np.arange(N + 1),
        x=x,
        u=np.stack([v, gdot], axis=1),
        direction=driving_direction(v),
        solver="synthetic",
        cost=1.5,
    )


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


@pytest.fixture(scope="module")
def plan():
    h1 = _half("pile_to_truck", np.array([0.0, 0.0, 0.0, 0.0]))
    h2 = _half("truck_to_pile", h1.x[-1].copy())
    return Plan(
        scenario="default",
        scenario_sha256="0" * 64,
        Ts=TS,
        N=N,
        vehicle=VehicleParams().__dict__.copy(),
        halves=[h1, h2],
    )


def _result(plan: Plan, offset: float) -> RunResult:
    """A run that follows the plan ``offset`` m to the left, logged at 20 Hz."""
    T = plan.half_duration
    t = np.arange(0.0, 2 * T + 1e-9, 0.05)
    t_knots = np.concatenate([plan.halves[0].t, plan.halves[1].t[1:] + T])
    x_knots = np.concatenate([plan.halves[0].x, plan.halves[1].x[1:]])
    u_knots = np.concatenate([plan.halves[0].u, plan.halves[1].u[1:]])
    x_ref = np.stack([np.interp(t, t_knots, x_knots[:, j]) for j in range(4)], axis=1)
    x = x_ref.copy()
    x[:, 1] += offset
    x[:, 3] = 0.01 * np.sin(t)  # a small articulation wobble, so the rate response is non-zero
    u_cmd = np.stack([np.interp(t, t_knots, u_knots[:, j]) for j in range(2)], axis=1)
    steps = np.arange(0.0, 2 * T, TS)
    return RunResult(
        t=t,
        x=x,
        speed=0.9 * u_cmd[:, 0],
        u_cmd=u_cmd,
        x_ref=x_ref,
        step_times=np.full(len(steps), 1e-3),
        step_success=np.ones(len(steps), bool),
        step_status=["ok"] * len(steps),
        step_injected=np.zeros(len(steps), bool),
        step_t=steps,
        step_u=np.zeros((len(steps), 2)),
        wall_time_s=0.1,
        sim_time_s=2 * T,
    )


@pytest.fixture(scope="module")
def results(plan):
    return {"lpv": _result(plan, 0.1), "lti": _result(plan, 0.3)}


BURDEN = {
    "horizons": [5, 10, 20],
    "controllers": {
        name: {
            str(h): {
                "median_s": k * h * 1e-4,
                "p5_s": k * h * 0.8e-4,
                "p95_s": k * h * 1.4e-4,
                "max_s": k * h * 2e-4,
                "count": 100,
            }
            for h in (5, 10, 20)
        }
        for name, k in (("lpv", 1.0), ("lti", 0.9), ("nl", 20.0))
    },
}


def _data_lines(ax):
    """Lines with more than two points: curves, not the axhline/axvline guides."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def _saved(fig: Figure, path) -> None:
    fig.savefig(path, dpi=40)
    assert path.stat().st_size > 1000


def test_synthetic_plan_has_one_cusp_per_half(plan):
    # Precondition of the plan checks below: the synthetic halves are what they claim.
    for h in plan.halves:
        assert cusp_count(h.u[:, 0]) == 1
        assert h.direction[1] == -1 and h.direction[-2] == 1


def test_cusp_indices_picks_the_slowest_knot_between_opposite_moving_knots():
    v = np.array([0.0, -0.5, -1.0, -0.3, 0.01, 0.4, 1.0, 0.0])
    assert cusp_indices(v) == [4]
    assert cusp_indices(np.array([0.0, 1.0, 1.0, 0.0])) == []
    assert cusp_indices(np.array([0.0, -1.0, 0.0, 1.0, 0.0, -1.0])) == [2, 4]
    # cusp_count (the plan check, the speed_sign_changes metric) counts the same reversals.
    assert [cusp_count(u) for u in (v, [0.0, 1.0, 1.0, 0.0], [0.0, -1.0, 0.0, 1.0, 0.0, -1.0])] == [1, 0, 2]


def test_safety_margin_outline_is_at_the_safety_distance():
    # The dashed margin is the level set sd = D of the planner's clearance function.
    rect = Rectangle(center=(1.0, -2.0), size=(4.0, 2.0), yaw=0.7)
    outline = viz.rounded_rectangle(rect, 0.8)
    np.testing.assert_allclose(signed_distance(outline, rect), 0.8, atol=1e-9)


def test_the_site_figure_draws_the_poses_as_the_outline_defines_them(scenario):
    """Each pose's rear frame, front frame and bucket are the outline's rectangles (issue 25): the bucket from
    the front frame's end to bucket_reach ahead of the front axle, bucket_width wide."""
    p = scenario.vehicle
    art = plotting.plot_site(scenario, ax=Figure().add_subplot())
    n = len(scenario.obstacles)
    for k, pose in enumerate((scenario.loading_pose, scenario.unloading_pose)):
        drawn = art.patches[2 * n + 4 * k : 2 * n + 4 * k + 3]
        for patch, (name, corners) in zip(drawn, part_polygons(np.asarray(pose), p).items()):
            np.testing.assert_allclose(patch.get_xy()[:4], corners, atol=1e-12, err_msg=name)
    bucket = part_polygons(np.zeros(4), p)["bucket"]
    nose = p.L_r + p.L_f + p.front_overhang
    np.testing.assert_allclose(sorted(set(np.round(bucket[:, 0], 9))), [nose, p.L_r + p.L_f + p.bucket_reach])
    np.testing.assert_allclose(np.ptp(bucket[:, 1]), p.bucket_width)


def test_articulation_rate_of_a_ramp_is_its_slope():
    t = np.linspace(0.0, 2.0, 41)
    np.testing.assert_allclose(plotting.articulation_rate(t, 0.1 * t), 0.1, atol=1e-12)


def test_plot_site_draws_obstacles_margins_names_and_poses(scenario):
    ax = Figure().add_subplot()
    art = plotting.plot_site(scenario, ax=ax)
    n = len(scenario.obstacles)
    # Per obstacle: margin + rectangle; per pose: two bodies, bucket, heading arrow.
    assert len(art.patches) == 2 * n + 2 * 4
    assert [t.get_text() for t in art.texts[:n]] == [o.name for o in scenario.obstacles]
    assert {t.get_text() for t in art.texts[n:]} == {"loading pose", "unloading pose"}
    bare = plotting.plot_site(scenario, ax=Figure().add_subplot(), poses=False, labels=False)
    assert len(bare.patches) == 2 * n and not bare.texts


def test_plot_plan_returns_artists_on_a_new_figure(scenario, plan, tmp_path):
    art = plotting.plot_plan(scenario, plan)
    assert isinstance(art.figure, Figure) and art.figure.axes == [art.ax]
    styles = [ln.get_linestyle() for ln in art.lines if ln.get_linewidth() > 1.5]
    # Each half: one reverse (dashed) and one forward (solid) rear-axle segment.
    assert styles.count("-") == 2 and styles.count("--") == 2
    cusps = [ln for ln in art.lines if ln.get_marker() == "X"]
    assert len(cusps) == 2
    assert art.ax.get_aspect() == 1.0
    assert art.ax.get_legend() is not None and "default" in art.ax.get_title()
    _saved(art.figure, tmp_path / "plan_axes.png")


def test_plot_plan_draws_on_a_given_axes(scenario, plan):
    fig = Figure()
    ax = fig.add_subplot()
    art = plotting.plot_plan(scenario, plan, ax=ax, outline_every=5)
    assert art.ax is ax and fig.axes == [ax]
    # Outlines at knots 5, 10, 15 of each half: rear body, front body, bucket.
    vehicle = [p for p in art.patches if p.get_alpha() is not None and p.get_alpha() < 0.5]
    assert len(vehicle) == 2 * 3 * 3


def test_plan_figure(scenario, plan, tmp_path):
    fig = plotting.plan_figure(scenario, plan)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    _, ax_v, ax_g = fig.axes
    assert len(_data_lines(ax_v)) == 2 and len(_data_lines(ax_g)) == 2  # one per half
    assert "min axle clearance" in fig._suptitle.get_text()
    _saved(fig, tmp_path / "plan.png")


def test_a_plan_by_the_outline_is_drawn_with_its_distance_and_its_frames_clearance(scenario, plan):
    """The legend, the dashed margin and the title say what the plan kept: the frames' distance
    (``outline_safety_distance``) and their smallest clearance, the axle points' beside it."""
    from dataclasses import replace as dc_replace

    outline = dc_replace(
        plan,
        collision_model="outline",
        halves=[dc_replace(h, min_frame_clearance_m=0.5 + 0.01 * k) for k, h in enumerate(plan.halves)],
    )
    fig = plotting.plan_figure(scenario, outline)
    title = fig._suptitle.get_text()
    assert "min frame clearance 0.50 m (outline)" in title and "axle points" in title
    ax_xy = fig.axes[0]
    labels = [t.get_text() for t in ax_xy.get_legend().get_texts()]
    assert f"outline distance {scenario.outline_safety_distance:g} m (frames)" in labels
    assert not any(label.startswith("safety margin") for label in labels)
    # The dashed margins are the outline distance from each rectangle (rounded corners included).
    rect = scenario.rectangles()[0]
    dashed = [p for p in ax_xy.patches if p.get_linestyle() not in ("-", "solid") and not p.get_fill()]
    widths = sorted(np.ptp(p.get_xy()[:, 0]) for p in dashed)
    assert any(np.isclose(w, rect.size[0] + 2 * scenario.outline_safety_distance, atol=0.05) for w in widths) or any(
        np.isclose(w, rect.size[1] + 2 * scenario.outline_safety_distance, atol=0.05) for w in widths
    )


def test_tracking_figure(scenario, plan, results, tmp_path):
    fig = plotting.tracking_figure(plan, results, scenario)
    assert len(fig.axes) == 3
    for ax in fig.axes[:2]:
        labels = [ln.get_label() for ln in ax.get_lines()]
        assert labels.count("plan") == 1 and "LPV-MPC" in labels and "LTI-MPC" in labels
    errors = _data_lines(fig.axes[2])
    assert len(errors) == 2
    # Legend order follows the paper (NL, LPV, LTI) and colours are the shared ones.
    assert errors[0].get_label().startswith("LPV-MPC") and errors[0].get_color() == viz.CONTROLLER_COLORS["lpv"]
    # The synthetic LTI run drives 0.3 m beside the straight plan: that is its error.
    lti = errors[1].get_ydata()
    np.testing.assert_allclose(np.median(lti), 0.3, atol=1e-6)
    _saved(fig, tmp_path / "tracking.png")


def test_angles_figure(plan, results, tmp_path):
    fig = plotting.angles_figure(plan, results)
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert [ln.get_label() for ln in _data_lines(ax)] == ["plan", "LPV-MPC", "LTI-MPC"]
    _saved(fig, tmp_path / "angles.png")


def test_commands_figure(plan, results, tmp_path):
    fig = plotting.commands_figure(results["lpv"], plan)
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert len(_data_lines(ax)) == 3  # plan, command, response
    response = _data_lines(fig.axes[1])[2].get_ydata()
    t = results["lpv"].t
    np.testing.assert_allclose(response[1:-1], 0.01 * np.cos(t[1:-1]), atol=1e-4)  # d/dt of 0.01 sin t
    _saved(fig, tmp_path / "commands.png")


def test_run_figures(scenario, plan, results, tmp_path):
    figs = plotting.run_figures(results["lpv"], plan, scenario, "lpv")
    assert set(figs) == {"tracking", "angles", "commands"}
    assert [len(f.axes) for f in (figs["tracking"], figs["angles"], figs["commands"])] == [3, 2, 2]
    assert len(_data_lines(figs["tracking"].axes[2])) == 1
    for name, fig in figs.items():
        _saved(fig, tmp_path / f"{name}.png")


def test_burden_figure(tmp_path):
    fig = plotting.burden_figure(BURDEN)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert [c.get_label() for c in ax.containers] == [
        "NL-MPC (median, p5-p95)",
        "LPV-MPC (median, p5-p95)",
        "LTI-MPC (median, p5-p95)",
    ]
    # Medians in ms: the LPV median at N = 10 is 1 ms.
    lpv = ax.containers[1].lines[0]
    np.testing.assert_allclose(lpv.get_ydata(), [0.5, 1.0, 2.0])
    _saved(fig, tmp_path / "burden.png")


def test_burden_figure_skips_missing_horizons_and_takes_int_keys():
    burden = {"horizons": [5, 10], "controllers": {"lpv": {5: {"median_s": 1e-3}}}}
    ax = plotting.burden_figure(burden).axes[0]
    assert len(ax.containers) == 1 and len(ax.containers[0].lines[0].get_xdata()) == 1


def test_unknown_controller_gets_its_name_and_a_colour():
    assert controller_label("mine") == "mine"
    assert viz.controller_color("mine") == viz.controller_color("mine")
    assert controller_label("nl") == "NL-MPC"


def test_plotting_never_imports_pyplot():
    code = "import sys, wl_drake.analysis.report, wl_drake.viz; sys.exit('matplotlib.pyplot' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
