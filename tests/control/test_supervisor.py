"""The safety supervisor (issue 13): it stops the machine before an obstacle placed on the path,
whatever the tracker does, and otherwise passes the tracker's command through untouched."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from wl_drake.control import SupervisorSettings, predicted_clearance
from wl_drake.model import Rectangle, VehicleParams, kept_clearances
from wl_drake.planning import point_clearances
from wl_drake.sim import CycleSettings, build_loading_cycle, simulate_cycle
from wl_drake.site import Obstacle

pytestmark = pytest.mark.loop


def _on_the_path(plan, half: int, knot: int, size=(1.0, 1.0)) -> Obstacle:
    """A block centred on the planned rear-axle path at one knot."""
    x = plan.halves[half].x[knot]
    return Obstacle(name="block", center=[float(x[0]), float(x[1])], size=list(size), yaw=0.0)


def _settings(collision_model="points", **kw):
    s = CycleSettings(**kw)
    s.supervisor = SupervisorSettings(enabled=True, collision_model=collision_model)
    return s


def test_predicted_clearance_sees_the_braking_distance():
    p = VehicleParams()
    wall = [Rectangle(center=(10.0, 0.0), size=(1.0, 10.0), yaw=0.0)]
    s = SupervisorSettings(collision_model="outline")
    x0 = np.array([0.0, 0.0, 0.0, 0.0])  # the bucket's edge at 3.2 + 2.2 m, wall face at 9.5 m
    at_rest = predicted_clearance(x0, 0.0, [0.0, 0.0], wall, p, s)
    assert at_rest == pytest.approx(9.5 - p.L_r - p.L_f - p.bucket_reach, abs=1e-9)
    points = SupervisorSettings(collision_model="points")  # the front axle at 3.2 m
    assert predicted_clearance(x0, 0.0, [0.0, 0.0], wall, p, points) == pytest.approx(9.5 - p.L_r - p.L_f, abs=1e-9)
    moving = predicted_clearance(x0, 2.0, [2.0, 0.0], wall, p, s)
    # at 2 m/s: 0.8 m during the reaction, then at least v tau = 2 m while braking
    assert moving < at_rest - 2.5
    backwards = predicted_clearance(x0, -2.0, [-2.0, 0.0], wall, p, s)
    assert backwards == pytest.approx(at_rest, abs=1e-9)


@pytest.mark.parametrize("controller", ["lpv", "lti", pytest.param("nl", marks=pytest.mark.slow)])  # NL: ~20 s
def test_stops_before_an_obstacle_on_the_path(controller, default_scenario, default_plan):
    """A block dropped onto the truck -> pile path: the machine stops short of it by at least the
    stop margin, at rest (the axle points, as the point model's planner measures clearance)."""
    block = _on_the_path(default_plan, 1, 60)
    scenario = replace(default_scenario, obstacles=[*default_scenario.obstacles, block])
    settings = _settings()
    diagram, systems = build_loading_cycle(
        scenario, default_plan, controller=controller, plant="highfidelity", settings=settings
    )
    result = simulate_cycle(diagram, systems, scenario, default_plan, settings)
    assert result.safe_stopped, "the supervisor did not stop"
    assert result.safe_stop_reason == "predicted clearance below the stop margin"
    assert 0.0 < result.safe_stop_t < 2 * default_plan.half_duration
    clearance = point_clearances(result.x, scenario.vehicle, [block.rectangle()]).min()
    assert clearance >= settings.supervisor.stop_margin, clearance
    assert abs(result.speed[-1]) < 0.01  # at rest at the end


def test_stops_before_a_frame_would_touch_a_block_the_axle_points_pass(default_scenario, default_plan):
    """Issue 25: a block beside the planned path, 1.0 m from the rear axle's track (the three axle points pass
    it at the sites' safety distance, the 2.6 m wide frames would run 0.3 m into it), on the reversing leg
    from the pile (before the point model's plan takes a frame through the pile's corner): the supervisor
    on the outline stops the machine with every part at least the stop margin from it, at rest."""
    x = default_plan.halves[0].x[25]
    left = np.array([-np.sin(x[2]), np.cos(x[2])])
    side = (
        1.0 if np.dot(np.asarray(default_scenario.obstacles[0].center) - x[:2], left) < 0 else -1.0
    )  # away from the pile
    centre = x[:2] + side * (1.0 + 0.5) * left
    block = Obstacle(name="block", center=[float(centre[0]), float(centre[1])], size=[1.0, 1.0], yaw=float(x[2]))
    scenario = replace(default_scenario, obstacles=[*default_scenario.obstacles, block])
    settings = _settings("outline", lateral_offset=0.0)
    diagram, systems = build_loading_cycle(
        scenario, default_plan, controller="lpv", plant="kinematic", settings=settings
    )
    result = simulate_cycle(diagram, systems, scenario, default_plan, settings)
    assert result.safe_stopped and 0.0 < result.safe_stop_t < 25 * default_plan.Ts  # before the block
    rect = block.rectangle()
    assert kept_clearances(result.x, scenario.vehicle, [rect]).min() >= settings.supervisor.margin - 1e-3
    assert settings.supervisor.margin == settings.supervisor.outline_stop_margin
    assert abs(result.speed[-1]) < 0.01


def test_guards_a_tracker_whose_every_solve_fails(default_scenario, default_plan):
    block = _on_the_path(default_plan, 0, 40)
    scenario = replace(default_scenario, obstacles=[*default_scenario.obstacles, block])
    settings = _settings(inject_solver_failure_rate=1.0)
    diagram, systems = build_loading_cycle(
        scenario, default_plan, controller="lpv", plant="highfidelity", settings=settings
    )
    result = simulate_cycle(diagram, systems, scenario, default_plan, settings)
    assert not result.step_success.any()
    assert result.safe_stopped
    assert point_clearances(result.x, scenario.vehicle, [block.rectangle()]).min() >= settings.supervisor.stop_margin


def test_passes_the_command_through_when_clear(default_scenario, default_plan):
    """On the kinematic plant from the nominal pose nothing comes near: no stop, and the machine is
    driven by the tracker's own commands: the supervisor passes them straight through, so the run is the
    run without it (to the integrator's tolerance: its check events split the integration steps)."""
    on = _settings(lateral_offset=0.0)
    diagram, systems = build_loading_cycle(
        default_scenario, default_plan, controller="lpv", plant="kinematic", settings=on
    )
    with_supervisor = simulate_cycle(diagram, systems, default_scenario, default_plan, on)
    assert not with_supervisor.safe_stopped
    off = replace(on, supervisor=SupervisorSettings(enabled=False))
    diagram, systems = build_loading_cycle(
        default_scenario, default_plan, controller="lpv", plant="kinematic", settings=off
    )
    without = simulate_cycle(diagram, systems, default_scenario, default_plan, off)
    # equal but for the integrator's steps, split by the supervisor's check events
    np.testing.assert_allclose(with_supervisor.x, without.x, rtol=0, atol=1e-5)
    np.testing.assert_allclose(with_supervisor.u_cmd, without.u_cmd, rtol=0, atol=1e-4)


def test_run_with_the_supervisor_exits_6_and_says_why(tmp_path, default_plan_file):
    """`run --supervisor on` with a stop margin above the offset start's clearance: the machine
    is stopped before it moves, exit 6, the stop in metrics.json and in the summary."""
    settings = tmp_path / "settings.yaml"
    settings.write_text("supervisor: {outline_stop_margin: 0.9}\n")  # the front frame starts 0.80 m from the pile
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wl_drake",
            "run",
            "--plan",
            default_plan_file,
            "--supervisor",
            "on",
            "--settings",
            str(settings),
            "--out",
            str(tmp_path / "run"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert r.returncode == 6, r.stderr
    assert "safe stop at t = 0.00 s" in r.stdout and "Traceback" not in r.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "safe_stopped"
    assert len(metrics["safe_stops"]) == 1 and metrics["collisions"] == 0
    assert metrics["safe_stops"][0]["predicted_clearance_m"] < 0.9


def test_compare_counts_and_announces_the_stops(tmp_path, default_plan_file, capsys):
    """A stop is never silent: the compare table has a stops column and a warning names the trackers."""
    from wl_drake import cli

    settings = tmp_path / "settings.yaml"
    settings.write_text("supervisor: {outline_stop_margin: 0.9}\n")  # every tracker is stopped at the start
    assert (
        cli.main(
            [
                "compare",
                "--plant",
                "kinematic",
                "--plan",
                default_plan_file,
                "--supervisor",
                "on",
                "--settings",
                str(settings),
                "--out",
                str(tmp_path / "c"),
                "--quiet",
            ]
        )
        == 0
    )
    out, err = capsys.readouterr()
    header = next(line for line in out.splitlines() if line.startswith("controller"))
    assert " stops " in header
    doc = json.loads((tmp_path / "c" / "comparison.json").read_text())
    assert [m["safe_stop_count"] for m in doc["results"].values()] == [1, 1, 1]
    assert "the safety supervisor stopped NL-MPC, LPV-MPC, LTI-MPC" in err


def test_vectorised_rollout_is_the_euler_loop():
    """euler_rollout (running sums) equals the step-by-step explicit Euler of eq. (1) with gamma clipped
    and the joint blocked at its limit (the step's rate is the clipped one, in theta's rate too)."""
    from wl_drake.model import VehicleParams, euler_rollout, f_rear

    p = VehicleParams()
    rng = np.random.default_rng(2)
    v = rng.uniform(-2.0, 2.0, 60)
    gdot = rng.uniform(-0.3, 0.3, 60)
    gdot[:20] = 0.3  # drives gamma into its limit: the clip is exercised
    gdot[40:] = 0.0
    x0 = np.array([1.0, -2.0, 0.7, 0.35])
    ours = euler_rollout(x0, v, gdot, 0.05, p)
    x = x0.copy()
    ref = [x.copy()]
    for vk, gk in zip(v, gdot):
        blocked = (np.clip(x[3] + 0.05 * gk, -p.gamma_max, p.gamma_max) - x[3]) / 0.05
        x = x + 0.05 * np.asarray(f_rear(x, [vk, blocked], p), float)
        ref.append(x.copy())
    np.testing.assert_allclose(ours, np.array(ref), rtol=0, atol=1e-12)
    assert np.abs(ours[:, 3]).max() == pytest.approx(p.gamma_max)
    # At the stop the commanded rate no longer turns the machine: the heading follows v alone.
    at_stop = euler_rollout(np.array([0.0, 0.0, 0.0, p.gamma_max]), np.ones(10), np.full(10, 0.3), 0.05, p)
    free = euler_rollout(np.array([0.0, 0.0, 0.0, p.gamma_max]), np.ones(10), np.zeros(10), 0.05, p)
    np.testing.assert_allclose(at_stop, free, rtol=0, atol=1e-12)
    # A start past gamma_max (a plant's end stop lies beyond it) is not pulled back to gamma_max.
    past = euler_rollout(np.array([0.0, 0.0, 0.0, 0.45]), np.ones(5), np.zeros(5), 0.05, p)
    assert np.all(past[:, 3] == 0.45)


@pytest.mark.parametrize(
    "v0,v_cmd,gdot",
    [(1.2, 1.5, 0.1), (-1.0, -1.4, -0.2), (0.0, 0.8, 0.0), (2.4, 2.5, 0.05), (0.5, -0.5, 0.2), (0.0005, 0.0, 0.0)],
)
def test_stopping_profile_is_the_step_rule(v0, v_cmd, gdot):
    """The closed-form profile equals the step rule of the module docstring, step for step."""
    from wl_drake.control.supervisor import stopping_profile

    p, s = VehicleParams(), SupervisorSettings(brake_deceleration=1.0)  # a_brake tau = 1 m/s: both braking phases
    dt = s.prediction_step_s
    ref_v, ref_g = [], []
    v, t = v0, 0.0
    while t < s.reaction_s - 1e-12 or abs(v) > 1e-3:
        ref_v.append(v)
        if t < s.reaction_s - 1e-12:
            v += float(np.clip(v_cmd - v, -p.a_max * dt, p.a_max * dt))
            ref_g.append(gdot)
        else:
            v -= np.copysign(min(abs(v) / s.brake_time_constant_s, s.brake_deceleration) * dt, v)
            ref_g.append(0.0)
        t += dt
    speeds, rates = stopping_profile(v0, v_cmd, gdot, p, s)
    assert len(speeds) == len(ref_v)
    np.testing.assert_allclose(speeds, ref_v, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rates, ref_g)


@pytest.mark.parametrize("collision_model", ["outline", "points"])
def test_the_broad_phase_changes_no_decision(collision_model):
    """``decide`` skips the rollout only where the reach bound proves no stop: on random states near and
    far from the site's obstacles its decision is the full rule's, and a skipped course's true smallest
    clearance is at or above the bound it returned."""
    from wl_drake.control.supervisor import (
        _clearance_now,
        clearance_course,
        decide,
        must_stop,
        part_reaches,
        stopping_profile,
    )
    from wl_drake.site import load_scenario

    scenario = load_scenario()
    p, obstacles, s = scenario.vehicle, scenario.rectangles(), SupervisorSettings(collision_model=collision_model)
    rng = np.random.default_rng(5)
    skipped = checked = 0
    for _ in range(400):
        x0 = np.array(
            [rng.uniform(-4.0, 9.0), rng.uniform(-5.0, 14.0), rng.uniform(-np.pi, np.pi), rng.uniform(-0.45, 0.45)]
        )
        v0, u = rng.uniform(-2.0, 2.0), np.array([rng.uniform(-2.0, 2.0), rng.uniform(-0.3, 0.3)])
        course = clearance_course(x0, v0, u, obstacles, p, s)
        if collision_model == "outline":
            speeds, rates = stopping_profile(v0, u[0], u[1], p, s)
            reach = part_reaches(x0[3], speeds, rates, p, s.prediction_step_s)
            for now, exact, lowest, r in zip(_clearance_now(x0, p, obstacles), course[0], course.min(axis=0), reach):
                if now >= 0.0:  # a lower bound where it is >= 0
                    assert now <= exact + 1e-12
                assert lowest >= exact - r - 1e-9  # no part comes closer than its reach
        stop, clearance = decide(x0, v0, u, obstacles, p, s)
        assert stop == must_stop(course, s)
        assert course.min() >= clearance - 1e-12
        if clearance == pytest.approx(course.min(), abs=1e-12):
            checked += 1
        else:
            skipped += 1
    assert skipped > 50 and checked > 50  # both branches exercised


def test_the_bound_now_is_the_outline_s_clearance_bound():
    """``_clearance_now`` (the broad phase's scalar bound) is ``clearance_bounds`` of the one state, the bucket
    only against obstacles it may not enter; at or above zero it is below the exact clearance."""
    from wl_drake.control.supervisor import _clearance_now
    from wl_drake.model import clearance_bounds

    p = VehicleParams()
    pile = Rectangle((9.0, 1.0), (2.0, 6.0), 0.3, name="pile", bucket_may_enter=True)
    rock = Rectangle((-4.0, 2.0), (1.0, 1.0), 0.0, name="rock")
    rng = np.random.default_rng(3)
    for _ in range(100):
        x = np.array([rng.uniform(-2, 4), rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-0.4, 0.4)])
        now = _clearance_now(x, p, [pile, rock])
        assert now == pytest.approx(clearance_bounds(x, p, [pile, rock]).min(axis=2)[0], abs=1e-12)
        for bound, exact in zip(now, kept_clearances(x, p, [pile, rock])[0]):
            if bound >= 0.0:
                assert bound <= exact + 1e-12


def test_the_scalar_signed_distance_is_the_vectorised_one():
    """``point_signed_distance`` (the supervisor's per-check path) equals ``signed_distance`` inside and
    outside rotated rectangles."""
    from wl_drake.model import Rectangle, point_signed_distance, signed_distance

    rng = np.random.default_rng(9)
    for yaw in (0.0, 0.4, -2.2, np.pi):
        rect = Rectangle((1.5, -0.5), (4.0, 2.0), yaw)
        pts = rng.uniform(-6.0, 6.0, (300, 2))
        scalar = np.array([point_signed_distance(float(x), float(y), rect) for x, y in pts])
        np.testing.assert_allclose(scalar, signed_distance(pts, rect), rtol=0, atol=1e-12)
        assert np.any(scalar < 0.0) and np.any(scalar > 0.0)


def test_the_kinematic_plant_is_predicted_with_its_own_speed_loop():
    """``supervisor.stopping: plant`` (default): on the kinematic plant the command in force for one tracker
    period, then the speed loop's 1/K_p; on the high-fidelity plant a period and the brakes' build-up, then
    1/K_p scaled by the heaviest machine's mass over the controller's; the multibody plant, a sloped site
    and ``stopping: settings`` as set."""
    from wl_drake.model.work_cycle import MATERIALS
    from wl_drake.sim.builder import stopping_settings
    from wl_drake.sim.plants import plant_spec

    s = CycleSettings()
    k = stopping_settings(s, plant_spec("kinematic"), 0.2)
    assert (k.reaction_s, k.brake_time_constant_s) == (0.2, pytest.approx(1.0 / s.speed_controller.kp))
    h = stopping_settings(s, plant_spec("highfidelity"), 0.2)
    heaviest = (
        20_000.0 + 1_500.0 + 3.5 * 1000.0 * max(m.loose_density_t_m3 * m.fill_factor[1] for m in MATERIALS.values())
    )
    assert h.reaction_s == pytest.approx(0.2 + 0.15)
    assert h.brake_time_constant_s == pytest.approx(heaviest / 20_000.0 / s.speed_controller.kp)
    assert stopping_settings(s, plant_spec("multibody"), 0.2) is s.supervisor
    for name in ("kinematic", "highfidelity"):  # measured on flat ground only
        assert stopping_settings(s, plant_spec(name), 0.2, flat=False) is s.supervisor
    s.supervisor = replace(s.supervisor, stopping="settings")
    assert stopping_settings(s, plant_spec("kinematic"), 0.2) is s.supervisor
    with pytest.raises(ValueError, match="stopping"):
        SupervisorSettings(stopping="guess").validate()


@pytest.mark.parametrize("v0", [0.5, 1.0, 2.5])
def test_the_kinematic_plants_stopping_model_bounds_its_stopping_distance(v0):
    """The invariant the supervisor's margin rests on: the point mass under the speed controller, told to
    stop (v_ref = 0 from v0, the integral at rest), travels no farther than the prediction with the
    plant's own model, whose command is held for a whole period first."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

    from wl_drake.control import SpeedController
    from wl_drake.control.supervisor import stopping_profile
    from wl_drake.plants import make_kinematic_plant
    from wl_drake.sim.builder import stopping_settings
    from wl_drake.sim.plants import plant_spec

    settings, p = CycleSettings(), VehicleParams()
    b = DiagramBuilder()
    plant = b.AddSystem(make_kinematic_plant(p, settings.longitudinal))
    speed = b.AddSystem(SpeedController(params=settings.speed_controller))
    zero = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(zero.get_output_port(), speed.GetInputPort("v_ref"))
    b.Connect(plant.GetOutputPort("speed"), speed.GetInputPort("speed"))
    b.Connect(speed.GetOutputPort("traction_cmd"), plant.GetInputPort("traction_cmd"))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0])).get_output_port(), plant.GetInputPort("articulation_rate_cmd"))
    log = b.AddSystem(VectorLogSink(1, 0.01))
    b.Connect(plant.GetOutputPort("speed"), log.get_input_port())
    diagram = b.Build()
    sim = Simulator(diagram)
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), np.zeros(4), v0)
    sim.AdvanceTo(8.0)
    v = log.FindLog(sim.get_context()).data()[0]
    travelled = 0.01 * np.sum(np.clip(v, 0.0, None))  # forward, until the loop's slow tail reverses it
    model = stopping_settings(settings, plant_spec("kinematic"), 0.2)
    speeds, _ = stopping_profile(v0, v0, 0.0, p, model)
    predicted = model.prediction_step_s * float(np.sum(speeds))
    assert travelled <= predicted, (travelled, predicted)
    # Not uselessly loose either: the rolling resistance, which the feed-forward no longer cancels at
    # v_ref = 0, brakes too, so the machine stops in 0.37-0.46 of the prediction (0.5, 1, 2.5 m/s).
    assert travelled > predicted / 3


@pytest.mark.parametrize("v0", [0.5, 2.5])
@pytest.mark.parametrize("payload_kg, traction_lag_s", [(0.0, 0.5), (6720.0, 0.5), (7800.0, 0.75)])
def test_the_high_fidelity_plants_stopping_model_bounds_its_stopping_distance(v0, payload_kg, traction_lag_s):
    """The invariant its margin rests on, on the high-fidelity plant: driven at v0 under the speed
    controller (the drivetrain's force and the integral settled), then told to stop (v_ref = 0), empty,
    with the heaviest bucket, and as the sweeps' slowest draw (payload +30 %, traction lag +50 %), it
    travels no farther than the prediction of its own model from the speed it had, and not uselessly
    less (the settings' 0.4 s and 1 s predicted 2.3-3.1 times the distance)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
    from pydrake.trajectories import PiecewisePolynomial

    from wl_drake.control import SpeedController
    from wl_drake.control.supervisor import stopping_profile
    from wl_drake.plants.builtin import heaviest_payload_kg
    from wl_drake.plants.highfidelity import make_highfidelity_plant
    from wl_drake.sim.builder import stopping_settings
    from wl_drake.sim.plants import plant_spec

    settings, p, t_stop, period = CycleSettings(), VehicleParams(), 6.0, 0.01
    hf = settings.highfidelity
    settings.highfidelity = replace(
        hf,
        mass=replace(hf.mass, payload_mass=max(hf.mass.payload_mass, payload_kg)),
        drivetrain=replace(hf.drivetrain, traction_time_constant=traction_lag_s),
    )
    assert payload_kg <= heaviest_payload_kg(settings)
    b = DiagramBuilder()
    plant = b.AddSystem(make_highfidelity_plant(p, settings.highfidelity, payload_until_s=100.0, seed=0))
    speed = b.AddSystem(SpeedController(params=settings.speed_controller))
    ref = PiecewisePolynomial.FirstOrderHold([0.0, 3.0, t_stop, t_stop + 1e-6, 20.0], [[0.0, v0, v0, 0.0, 0.0]])
    b.Connect(b.AddSystem(TrajectorySource(ref)).get_output_port(), speed.GetInputPort("v_ref"))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0])).get_output_port(), speed.GetInputPort("hold"))
    b.Connect(plant.GetOutputPort("speed"), speed.GetInputPort("speed"))
    b.Connect(speed.GetOutputPort("traction_cmd"), plant.GetInputPort("traction_cmd"))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0])).get_output_port(), plant.GetInputPort("articulation_rate_cmd"))
    log = b.AddSystem(VectorLogSink(1, period))
    b.Connect(plant.GetOutputPort("true_speed"), log.get_input_port())
    sim = Simulator(b.Build())
    pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.set_initial_state(pc, np.zeros(4), 0.0)
    plant.set_payload_mass(pc, payload_kg)
    sim.AdvanceTo(t_stop + 8.0)
    data = log.FindLog(sim.get_context())
    t, v = data.sample_times(), data.data()[0]
    at = float(v[np.searchsorted(t, t_stop)])
    travelled = period * np.sum(np.clip(v[t >= t_stop], 0.0, None))
    assert v[-1] < 0.01  # it stopped
    model = stopping_settings(settings, plant_spec("highfidelity"), 0.2)
    speeds, _ = stopping_profile(at, at, 0.0, p, model)
    predicted = model.prediction_step_s * float(np.sum(speeds))
    assert travelled <= predicted, (travelled, predicted)
    assert travelled > 0.3 * predicted  # 0.39-0.59 measured (0.5-2.5 m/s, these loads and lags)


@pytest.mark.slow  # a high-fidelity cycle, 40 s simulated
def test_a_stopped_machine_rests_where_it_stopped(default_scenario, default_plan):
    """The 500-draw sweep's draw 56 (docs/safety.md): stopped at the pile's corner, it came to rest above the
    margin and then crept 6.5 mm/s under v_ref = 0 to 7 mm inside it. The supervisor's held stop now holds
    it with the brake: no motion after it has come to rest, every part at least the margin away."""
    from wl_drake.analysis.sweep.draws import SweepRanges, draw_runs

    draw = draw_runs(57, 0, ranges=SweepRanges(lateral_offset_m=1.5, heading_offset_rad=0.2))[56]
    settings = draw.settings(CycleSettings())
    diagram, systems = build_loading_cycle(
        default_scenario, default_plan, controller="lpv", plant="highfidelity", settings=settings
    )
    result = simulate_cycle(diagram, systems, default_scenario, default_plan, settings)
    assert result.safe_stopped
    rest = result.t >= result.safe_stop_t + 3.0  # the stop's decay is over
    assert np.ptp(result.x[rest, 0]) < 1e-3 and np.ptp(result.x[rest, 1]) < 1e-3  # m: no creep
    kept = kept_clearances(result.x, default_scenario.vehicle, default_scenario.rectangles()).min(axis=1)
    assert kept[-1] >= settings.supervisor.outline_stop_margin
