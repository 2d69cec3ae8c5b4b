"""The three plants on the same open-loop inputs (wl_drake.analysis.crosscheck), and the multibody
geometry replayed through MeshcatVisualizer (wl_drake.plants.multibody.replay, drawn by
wl_drake.viz.body_replay).

Bounds are the measured values of docs/multibody_plant.md ("Cross-check of the three plants") with
margin; each would fail if a plant's speed loop, servo or no-slip rolling changed.
"""

import base64
import itertools
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from wl_drake.analysis import crosscheck as cc
from wl_drake.model import VehicleParams
from wl_drake.planning import Plan, PlanHalf, driving_direction
from wl_drake.plants.multibody import BODY_PATHS, PAYLOAD_PATH, MultibodyReplay
from wl_drake.plants.multibody.harness import plan_inputs
from wl_drake.sim import CycleSettings, RunResult, build_loading_cycle, plant_replay, simulate_cycle
from wl_drake.viz import external_references, make_meshcat, record_body_html, record_body_replay, scene_paths

PLANTS = ("kinematic", "highfidelity", "multibody")
"""wl-drake's own plants, which the cross-check compares (a plugin plant installed beside it is not one)."""

pytestmark = pytest.mark.loop

VEHICLE = VehicleParams()


def _run(name, inputs, until=cc.EMPTY_UNTIL_S):
    return cc.simulate(name, inputs, vehicle=VEHICLE, settings=cc.crosscheck_settings(), payload_until_s=until)


def _straight_plan(n: int = 20, ts: float = 0.2) -> Plan:
    """Reverse 3 m and come back: a small stand-in for a planned cycle."""
    t = ts * np.arange(n + 1)
    xs = -3.0 * np.sin(np.linspace(0.0, np.pi / 2, n + 1))
    x = np.column_stack([xs, np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    v = np.gradient(xs, t)
    halves = [
        PlanHalf("pile_to_truck", t, x, np.column_stack([v, 0 * v]), driving_direction(v)),
        PlanHalf("truck_to_pile", t, x[::-1].copy(), np.column_stack([-v[::-1], 0 * v]), driving_direction(-v)),
    ]
    return Plan("default", "0" * 64, ts, n, VEHICLE.__dict__.copy(), halves)


# -- the numbers ------------------------------------------------------------------------------------


def test_step_metrics_of_a_first_order_response():
    t = np.arange(0.0, 30.0, 0.01)
    v = np.where(t < 1.0, 0.0, 1.2 * (1.0 - np.exp(-(t - 1.0) / 0.5)))
    m = cc.step_metrics(t, v, start=1.0, end=30.0, before=0.0, after=1.2)
    assert m["rise_s"] == pytest.approx(0.5 * np.log(9.0), abs=0.02)
    assert m["overshoot_pct"] == 0.0
    assert abs(m["steady_error_pct"]) < 1e-6
    assert m["later_error_pct"] == pytest.approx(-100.0 * np.exp(-cc.TRANSIENT_AFTER_S / 0.5), abs=1e-3)


def test_path_deviation_ignores_timing_but_not_shape():
    t = np.linspace(0.0, 10.0, 501)
    arc = np.column_stack([5 * np.sin(t / 5), 5 * (1 - np.cos(t / 5)), t / 5, 0 * t])
    slow = cc.Response("a", t, arc, np.ones_like(t), np.zeros((len(t), 2)))
    late = np.column_stack([np.interp(0.8 * t, t, arc[:, i]) for i in range(4)])  # same arc, 80 % of the speed
    fast = cc.Response("b", t, late, 0.8 * np.ones_like(t), np.zeros((len(t), 2)))
    d = cc.differences(slow, fast)
    assert d["max_gap_m"] > 1.5 and d["path_deviation_m"] < 1e-3
    assert d["travelled_diff_m"] == pytest.approx(2.0, rel=0.01)
    wide = cc.Response("c", t, arc * [1.1, 1.1, 1, 1], np.ones_like(t), np.zeros((len(t), 2)))
    assert cc.differences(slow, wide)["path_deviation_m"] > 0.1


def test_table_has_every_plant_pair_and_the_plan():
    plan = _straight_plan()
    short = cc.Inputs(*plan_inputs(plan), 2 * plan.half_duration)
    runs = {name: _run(name, short) for name in PLANTS}
    responses = {"speed_step": dict.fromkeys(cc.PAYLOADS, runs), "cycle": {"cycle": runs}}
    rows = cc.pair_rows(responses, plan)
    pairs = {(r["case"], r["payload"], r["pair"]) for r in rows}
    for a, b in itertools.combinations(PLANTS, 2):
        for case, payload in (("speed_step", "loaded"), ("speed_step", "empty"), ("cycle", "cycle")):
            assert (case, payload, f"{a} / {b}") in pairs
    assert {(("cycle", "cycle", f"{name} / plan")) for name in PLANTS} <= pairs
    assert len(rows) == 3 + 3 + 3 + 3
    table = cc.markdown_table(rows, cc.PAIR_COLUMNS)
    assert table.count("\n") == len(rows) + 1 and "highfidelity / multibody" in table
    # The kinematic plant is the plan's model: on this straight reverse it stays on the planned line and
    # articulates exactly as commanded; its speed loop lags the plan, so it overshoots the cusp at -3 m,
    # which is its path's deviation from the plan's.
    kin = next(r for r in rows if r["pair"] == "kinematic / plan")
    assert np.abs(runs["kinematic"].x[:, 1]).max() < 1e-9 and kin["max_dgamma"] < 1e-9
    assert kin["path_deviation_m"] == pytest.approx(-3.0 - runs["kinematic"].x[:, 0].min(), abs=1e-3)
    assert kin["path_deviation_m"] > 0.01


def test_multibody_follows_the_kinematic_path_on_flat_ground():
    """The articulation step at 0.5 m/s, empty (the kinematic plant's 20 t): the multibody plant with
    point contact rolls without slip, so its path has the kinematic one's shape; its servo lags 0.2 s."""
    inputs = cc.articulation_step_inputs()
    kin, mb = _run("kinematic", inputs), _run("multibody", inputs)
    d = cc.differences(kin, mb)
    assert d["path_deviation_m"] < 0.05  # measured 0.027 m
    assert abs(d["final_dtheta"]) < 0.02  # measured 0.010 rad
    assert d["max_dgamma"] < 0.05  # 0.2 rad/s x 0.2 s of servo lag = 0.04 rad
    assert cc.articulation_lag(mb) == pytest.approx(0.2, abs=0.03)
    assert abs(cc.articulation_lag(kin)) < 0.02  # ideal articulation
    assert abs(d["travelled_diff_m"]) < 0.1 * cc.travelled(kin)[-1]


@pytest.mark.slow
def test_crosscheck_of_the_default_cycle(default_plan):
    check = cc.run_crosscheck(default_plan)
    rows = check.step_rows
    assert {(r["plant"], r["payload"]) for r in rows} == {
        ("kinematic", "none"),
        ("highfidelity", "loaded"),
        ("multibody", "loaded"),
        ("highfidelity", "empty"),
        ("multibody", "empty"),
    }
    # Speed steady states of all three plants agree within 2 % (the PI loop's integral removes
    # each plant's load), forward and after the reversal.
    for key in ("fwd_steady_error_pct", "rev_steady_error_pct"):
        errors = [r[key] for r in rows]
        assert max(errors) - min(errors) < 2.0, (key, errors)
    # High-fidelity and multibody share the drivetrain and the servo: they agree closely.
    hf_mb = [r for r in check.pair_rows if r["pair"] == "highfidelity / multibody"]
    assert len(hf_mb) == 5
    for r in hf_mb:
        limit = 0.15 if r["case"] == "cycle" else 0.03  # measured 0.075 m and <= 0.014 m
        assert r["max_gap_m"] < limit and r["max_dgamma"] < 0.005, r
    pairs = {(r["case"], r["payload"], r["pair"]) for r in check.pair_rows}
    assert len(pairs) == len(check.pair_rows) == 5 * 3 + 3
    assert "| cycle | cycle | multibody / plan |" in check.markdown()


# -- the multibody geometry in Meshcat ----------------------------------------------------------------


def _synthetic_result(t: np.ndarray, x: np.ndarray) -> RunResult:
    z = np.zeros(0)
    return RunResult(
        t,
        x,
        np.gradient(x[:, 0], t),
        np.zeros((len(t), 2)),
        x.copy(),
        z,
        z.astype(bool),
        [],
        z.astype(bool),
        z,
        np.zeros((0, 2)),
        0.0,
        float(t[-1]),
    )


def test_wheels_roll_their_centres_travel():
    settings = CycleSettings()
    replay = MultibodyReplay(make_meshcat(), VEHICLE, settings.multibody, payload_until_s=20.0, seed=settings.seed)
    radii = replay.loader.statics(replay.params.bodies.payload_mass)[1]
    s = np.linspace(0.0, 2.0, 41)
    straight = np.column_stack([s, 0 * s, 0 * s, 0 * s])
    angles = replay.wheel_angles(straight)
    assert angles[-1] == pytest.approx([2.0 / radii[0]] * 2 + [2.0 / radii[1]] * 2, rel=1e-9)
    # Turning left on a circle at gamma = 0.3: the right (outer) wheels roll further than the left.
    gamma, L_r, L_f = 0.3, VEHICLE.L_r, VEHICLE.L_f
    curvature = np.sin(gamma) / (L_r * np.cos(gamma) + L_f)
    turn = np.column_stack(
        [
            np.sin(curvature * s) / curvature,
            (1 - np.cos(curvature * s)) / curvature,
            curvature * s,
            np.full_like(s, gamma),
        ]
    )
    left_rear, right_rear, left_front, right_front = replay.wheel_angles(turn)[-1]
    assert right_rear > 2.0 / radii[0] > left_rear and right_front > left_front
    assert (right_rear - left_rear) * radii[0] == pytest.approx(replay.params.wheels.track * curvature * 2.0, rel=1e-3)


def _animations(html: str) -> list[dict]:
    msgpack = pytest.importorskip("msgpack")
    for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        message = msgpack.unpackb(base64.b64decode(blob), raw=False, strict_map_key=False)
        if message.get("type") == "set_animation":
            return message["animations"]
    return []


def test_payload_is_hidden_once_dumped(default_scenario):
    plan = _straight_plan(n=100)  # a 20 s half: dumped over 20-21 s
    t = np.arange(18.0, 23.0 + 1e-9, 0.05)
    x = np.column_stack([0.5 * (t - 18.0), 0 * t, 0 * t, 0 * t])
    meshcat = make_meshcat()
    replay = record_body_replay(
        meshcat,
        default_scenario,
        plan,
        _synthetic_result(t, x),
        plant_replay("multibody", default_scenario, plan, CycleSettings()),
    )
    emptied = replay.emptied_at()
    assert emptied == pytest.approx(20.9)
    visible = [
        a
        for a in _animations(meshcat.StaticHtml())
        if a["path"] == PAYLOAD_PATH and any(tr["name"] == ".visible" for tr in a["clip"]["tracks"])
    ]
    assert len(visible) == 1
    keys = visible[0]["clip"]["tracks"][0]["keys"]
    fps = visible[0]["clip"]["fps"]
    assert [(k["time"] / fps, k["value"]) for k in keys] == [
        (pytest.approx(18.0), True),
        (pytest.approx(emptied, abs=0.05), False),
    ]


@pytest.fixture(scope="module")
def multibody_page(default_scenario, default_plan, tmp_path_factory) -> Path:
    """The first 4 s of ``wl-drake run --plant multibody`` (LPV-MPC) replayed on the multibody geometry."""
    diagram, systems = build_loading_cycle(default_scenario, default_plan, controller="lpv", plant="multibody")
    result = simulate_cycle(diagram, systems, default_scenario, default_plan, t_final=4.0)
    return record_body_html(
        default_scenario,
        default_plan,
        result,
        tmp_path_factory.mktemp("multibody") / "multibody.html",
        plant_replay("multibody", default_scenario, default_plan, CycleSettings()),
    )


def test_multibody_html_is_self_contained_and_draws_the_bodies(multibody_page):
    html = multibody_page.read_text(encoding="utf-8")
    assert external_references(html) == []
    paths = scene_paths(html)
    assert set(BODY_PATHS) <= paths
    for wheel in ("rear_left", "front_right"):
        assert {
            f"/drake/multibody/wheels/{wheel}_wheel/wheels/tyre",
            f"/drake/multibody/wheels/{wheel}_wheel/wheels/spoke",
        } <= paths
    assert "/drake/site/obstacles/pile" in paths and "/drake/site/obstacles/truck" in paths
    assert "/drake/multibody/ground" not in paths  # the site's ground replaces the plant's
    animated = {a["path"] for a in _animations(html)}
    assert set(BODY_PATHS) <= animated  # every body moves in the recording, the wheels too


def _yellow(png: Path) -> np.ndarray:
    img = (imread(png)[..., :3] * 255.0).round().astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 170) & (g > 150) & (b < 78) & (g - b > 100)  # the frames' paint, lit or shaded


@pytest.mark.slow
def test_multibody_recording_plays_offline_in_chromium(multibody_page, chromium_screenshots):
    with tempfile.TemporaryDirectory() as folder:
        # The 4 s recording loops: 1.5 s and 3.5 s of virtual time are two different frames.
        shots = [Path(folder) / f"{k}.png" for k in range(2)]
        chromium_screenshots([(multibody_page, shots[0], 1500), (multibody_page, shots[1], 3500)])
        early, late = (_yellow(png) for png in shots)
    assert early.sum() > 2000, "no multibody-yellow pixels: the frames are not drawn"
    assert (early != late).sum() > 500, "the machine did not move between the screenshots"
