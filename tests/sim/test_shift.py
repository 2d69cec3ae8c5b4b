"""A working shift (``wl-drake operate``, issue 14): cycles in a row from where the machine stands,
unreachable trucks skipped, ``--resume`` equal to an uninterrupted shift, the truck in the Context.

The shifts here run on the kinematic plant, one on the multibody plant. Planning dominates their cost (~17 s per cycle), so a
cycle planned once is not planned again for the same (truck, start pose, start time, knot hint): a
resumed shift, whose starts equal the uninterrupted one's when it is right, gets the same plans,
and a start that differed would miss the memo and plan anew.
"""

import math
import pickle
from dataclasses import asdict, replace

import numpy as np
import pytest

import wl_drake.analysis.shift.runner as shift_runner
import wl_drake.planning.shift_cycle as planning
from wl_drake.analysis.shift import energy_kj, run_shift
from wl_drake.analysis.shift.figure import shift_figure, shift_html
from wl_drake.cli import main
from wl_drake.control import MpcSettings, ReplanSettings, SafetySupervisor
from wl_drake.errors import PlanningError
from wl_drake.planning import SHIFT_EXTRA_KNOTS, PlannerOptions, ShiftSettings
from wl_drake.plants import make_highfidelity_plant, make_multibody_plant
from wl_drake.sim import CycleSettings, build_loading_cycle
from wl_drake.sim.builder import initial_state
from wl_drake.sim.shift import ShiftJob, checked_job
from wl_drake.sim.snapshot import NotCopied, load_object, restore_snapshot, take_snapshot
from wl_drake.site.truck import TruckPose, place_truck
from wl_drake.store import STATE_NAME, read_paths
from wl_drake.store.shift_files import WALL_COLUMNS, read_rows

pytestmark = pytest.mark.loop

NOMINAL = TruckPose(2.7, 12.2, math.pi)
MOVED = TruckPose(2.2, 12.7, 3.0)


FULL_T = 3.5 * 1.72
"""A heaped bucket of the default site's material (t): the rated 3.5 m^3 at 1.72 t/m^3 (wl_drake.model.work_cycle)."""

SHIFT = ShiftSettings(n_max_factor=1.0, confirm_iterations=400)
"""Halves up to N = 100 (the default site's shortest are ~60), a cheap confirmation of a skipped cycle."""


SEARCH = PlannerOptions(collision_model="points", timing="fixed")
"""The planner these tests of the shift's mechanics pin: the shortest-half search by the axle points (a
shift's default before issue 26's free-time planner). Their first cycle starts 0.3 m beside the pose on
the kinematic plant, where the free-time plan's braking at the pile is stopped by the supervisor
(docs/operation.md, "The free-time planner by default"); the default is run by the CLI's test below."""


def _job(scenario, trucks):
    return ShiftJob(scenario, trucks, "lpv", "kinematic", CycleSettings(lateral_offset=0.3), SHIFT, SEARCH)


def test_a_shift_plans_by_the_outline_in_one_free_time_solve_by_default(default_scenario):
    job = checked_job(ShiftJob(default_scenario, [NOMINAL], plant="kinematic"))
    assert (job.planner.collision_model, job.planner.timing) == ("outline", "free")
    assert job.settings.supervisor.collision_model == "outline"  # one model for the run


@pytest.fixture(scope="module", autouse=True)
def planned_once():
    import wl_drake.planning.shift_ahead as ahead

    memo = {}
    plan = ahead.plan_shift_cycle

    def memoised(scenario, truck, start, t0, *, cfg, settings, n_start=None, min_duration_s=(0.0, 0.0), warm=None):
        # A free-time shift plans warm from the last cycle's plan: its knots are part of the key.
        warm_key = None if warm is None else b"".join(h.x.tobytes() for h in warm.halves)
        key = (
            warm_key,
            scenario.sha256(),
            truck,
            np.asarray(start, float).tobytes(),
            t0,
            n_start,
            repr(cfg),
            repr(settings),
            min_duration_s,
        )
        if key not in memo:
            memo[key] = plan(
                scenario,
                truck,
                start,
                t0,
                cfg=cfg,
                settings=settings,
                n_start=n_start,
                min_duration_s=min_duration_s,
                warm=warm,
            )
        return memo[key]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ahead, "plan_shift_cycle", memoised)
        yield memo


@pytest.fixture(scope="module")
def shifts(default_scenario, tmp_path_factory):
    """Two cycles uninterrupted (``a``), and the same shift interrupted once its first cycle is booked, then
    resumed (``b``, its state after cycle 1): the interrupt comes where a Ctrl-C would, with the next
    cycle's plan requested ahead and kept in the state."""
    a, b = tmp_path_factory.mktemp("shift_a"), tmp_path_factory.mktemp("shift_b")
    trucks = [NOMINAL, MOVED]
    run_shift(_job(default_scenario, trucks), a)
    after_first = _interrupted_after_the_first_cycle(_job(default_scenario, trucks), b)
    run_shift(_job(default_scenario, trucks), b, resume=True)
    return a, b, after_first


def _interrupted_after_the_first_cycle(job: ShiftJob, out):
    """Run ``job`` into ``out`` until its first cycle is booked, then a KeyboardInterrupt (where a Ctrl-C
    would come); returns the state saved for ``--resume``, the next cycle's plan requested in it."""
    booked = shift_runner._FolderBook.booked

    def then_interrupted(self, k, row, state):
        booked(self, k, row, state)
        raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(shift_runner._FolderBook, "booked", then_interrupted)
        with pytest.raises(KeyboardInterrupt):
            run_shift(job, out)
    saved = load_object(out / STATE_NAME)
    assert saved.next_cycle == 1 and saved.ahead is not None
    return saved


def test_the_second_cycle_starts_from_the_first_ones_end_state(shifts, default_scenario):
    a, _, after_first = shifts
    rows = read_rows(a / "cycles.csv")
    assert [r["status"] for r in rows] == ["completed", "completed"]
    # The machine's pose in the state saved after cycle 1, read through the plant's own port.
    diagram, systems = build_loading_cycle(
        after_first.scenario,
        after_first.plan,
        plant="kinematic",
        settings=CycleSettings(lateral_offset=0.3),
        log_forces=True,
    )
    context = diagram.CreateDefaultContext()
    restore_snapshot(context, after_first.snapshot)
    end = systems.plant.GetOutputPort("state").Eval(systems.plant.GetMyContextFromRoot(context))
    start = np.array([rows[1][f"start_{k}"] for k in ("x", "y", "theta", "gamma")])
    np.testing.assert_array_equal(start, end)
    assert np.hypot(*(start[:2] - default_scenario.loading_pose[:2])) > 1e-3  # not the nominal pose
    # The simulation holds the wait for the plan and drives the halves (haul, return); the dwells (fill,
    # dump) are booked in the cycle's time beside them.
    driven = rows[0]["haul_s"] + rows[0]["return_s"]
    assert rows[0]["plan_wait_s"] > 0.0  # the first plan's stated latency
    assert rows[1]["t_start_s"] == pytest.approx(rows[0]["t_start_s"] + rows[0]["plan_wait_s"] + driven)
    assert rows[0]["cycle_time_s"] == pytest.approx(
        rows[0]["plan_wait_s"] + driven + rows[0]["fill_s"] + rows[0]["dump_s"]
    )  # no boom wait
    # One timeline: the second cycle's log starts where the first one's ended (no restart at t = 0).
    paths = read_paths(a / "paths.csv")
    assert paths[1][0, 0] == pytest.approx(rows[1]["t_start_s"])
    assert paths[1][-1, 0] <= rows[1]["t_start_s"] + rows[1]["haul_s"] + rows[1]["return_s"] + 1e-9
    # Each cycle ends on its own timeline, at the truck of its row.
    assert (rows[1]["truck_x"], rows[1]["truck_y"]) == (MOVED.x, MOVED.y)
    assert all(r["payload_t"] == pytest.approx(r["fill_factor"] * FULL_T) and r["min_clearance_m"] > 0.3 for r in rows)


def test_the_first_cycle_starts_where_the_machine_stands_before_the_shift(shifts, default_scenario):
    """The settings' start (the loading pose 0.3 m to the left here), not the new loop's plant default (the
    origin, which only the default site's loading pose is: the quarry's first cycle started 11 m from its
    plan until 2026-12-24), both in the row and in the first logged sample."""
    a, _, _ = shifts
    row = read_rows(a / "cycles.csv")[0]
    expected = initial_state(default_scenario, CycleSettings(lateral_offset=0.3))
    assert np.hypot(*expected[:2]) == pytest.approx(0.3)  # a start the origin is not
    np.testing.assert_allclose([row[f"start_{k}"] for k in ("x", "y", "theta", "gamma")], expected, atol=1e-12)
    np.testing.assert_allclose(read_paths(a / "paths.csv")[0][0, 1:5], expected, atol=1e-9)


def test_resume_gives_the_rows_of_an_uninterrupted_shift(shifts):
    a, b, _ = shifts
    ra, rb = read_rows(a / "cycles.csv"), read_rows(b / "cycles.csv")
    assert len(ra) == len(rb) == 2
    for x, y in zip(ra, rb):
        assert {k: v for k, v in x.items() if k not in WALL_COLUMNS} == {
            k: v for k, v in y.items() if k not in WALL_COLUMNS
        }


def test_the_shift_figure_and_summary(shifts, default_scenario):
    a, _, _ = shifts
    import json

    summary = json.loads((a / "shift.json").read_text())
    assert summary["done"] == 2 and summary["collided"] == 0
    # What the shift planned and guarded by, for a reader of the file alone.
    assert (summary["collision_model"], summary["timing"]) == (SEARCH.collision_model, SEARCH.timing)
    rows = read_rows(a / "cycles.csv")
    assert summary["tonnes_per_hour"] == pytest.approx(sum(r["payload_t"] for r in rows) / summary["simulated_time_h"])
    assert summary["tonnes_per_working_hour"] == pytest.approx(summary["tonnes_per_hour"] * 50.0 / 60.0)
    assert summary["lift_energy_per_tonne_kj"] > 0
    assert summary["traction_energy_per_tonne_kj"] > 0
    # The driving cycle (the cycle's time without the fill and the dump) is the sum of the driven phases
    # and the waits: what a cycle was before issue 29.
    done = [r for r in rows if r["status"] == "completed"]
    driven = ("haul_s", "return_s", "boom_wait_s", "lower_wait_s", "plan_wait_s", "recovery_s")
    assert summary["mean_driving_cycle_s"] == pytest.approx(np.mean([sum(r[k] or 0.0 for k in driven) for r in done]))
    assert 0.0 < summary["mean_driving_cycle_s"] < summary["mean_cycle_time_s"] - summary["mean_fill_s"]
    assert summary["driving_cycles_per_hour"] == pytest.approx(3600.0 / summary["mean_driving_cycle_s"])
    fig = shift_figure(a, default_scenario)
    assert (a / "shift.png").stat().st_size > 10_000
    assert len(fig.axes) == 4
    # Offline by construction (write_static_html refuses a page that loads from the network).
    assert shift_html(a, default_scenario, a / "shift.html").stat().st_size > 1_000_000


@pytest.fixture(scope="module")
def multibody_shifts(default_scenario, tmp_path_factory):
    """``shifts`` on the multibody plant, with ``operate``'s replanning: its first cycle starts where the
    kinematic one's does (the memo's plan)."""
    a, b = tmp_path_factory.mktemp("mb_shift_a"), tmp_path_factory.mktemp("mb_shift_b")
    trucks = [NOMINAL, MOVED]
    settings = CycleSettings(
        lateral_offset=0.3, replan=ReplanSettings("deviation", extra_knots=list(SHIFT_EXTRA_KNOTS))
    )

    def job(trucks):
        return ShiftJob(default_scenario, trucks, "lpv", "multibody", settings, SHIFT)

    run_shift(job(trucks), a)
    _interrupted_after_the_first_cycle(job(trucks), b)
    run_shift(job(trucks), b, resume=True)
    return a, b, settings


def test_a_multibody_shift_loads_dumps_and_resumes(multibody_shifts, default_scenario):
    a, b, settings = multibody_shifts
    ra, rb = read_rows(a / "cycles.csv"), read_rows(b / "cycles.csv")
    assert [r["status"] for r in ra] == [r["status"] for r in rb] == ["completed", "completed"]
    for r in ra:
        # The plant's own drive and brake forces: the loaded half needs more traction than the empty one
        # can brake back, and each cycle carries the full payload out and back empty.
        assert r["payload_t"] == pytest.approx(r["fill_factor"] * FULL_T) and r["min_clearance_m"] > 0.3
        assert r["traction_work_kj"] > r["braking_work_kj"] > 0.0
    assert ra[0]["traction_work_kj"] != ra[1]["traction_work_kj"]
    strip = WALL_COLUMNS
    assert {k: v for k, v in ra[0].items() if k not in strip} == {k: v for k, v in rb[0].items() if k not in strip}
    # Resumed after cycle 1: the same start, so the same plan; the contact solver's step memory is the one
    # value a snapshot cannot copy (wl_drake.sim.snapshot), so the second cycle agrees to its round-off.
    assert [ra[1][f"start_{k}"] for k in "xy"] == [rb[1][f"start_{k}"] for k in "xy"]
    assert (ra[1]["N0"], ra[1]["N1"]) == (rb[1]["N0"], rb[1]["N1"])
    assert rb[1]["mean_error_m"] == pytest.approx(ra[1]["mean_error_m"], abs=1e-3)
    assert rb[1]["traction_work_kj"] == pytest.approx(ra[1]["traction_work_kj"], rel=1e-3)
    # The shift's last event is in the saved Context: dumped at the truck of cycle 2, back at the pile empty.
    saved = load_object(a / STATE_NAME)
    diagram, systems = build_loading_cycle(
        saved.scenario, saved.plan, plant="multibody", settings=settings, log_forces=True
    )
    context = diagram.CreateDefaultContext()
    restore_snapshot(context, saved.snapshot)
    plant = systems.plant
    plant_context = plant.GetMyContextFromRoot(context)
    assert plant.payload_until(plant_context) == pytest.approx(saved.plan.half_end(0))
    assert plant.model.payload.get_mass(plant.GetSubsystemContext(plant.model.plant, plant_context)) == 0.0
    # The boom was lifted on the way out and lowered on the way back: commanded back to carry at the truck.
    phi_0, t_0, phi_1 = plant.boom_command(plant_context)
    assert phi_1 == plant.boom.carry_angle and t_0 == pytest.approx(saved.plan.half_end(0))
    assert phi_0 == pytest.approx(plant.boom.dump_angle(default_scenario.work_cycle.truck_side_height))


@pytest.mark.slow  # plans a cycle and confirms a skip
def test_an_unreachable_truck_is_skipped_with_its_reason_and_the_next_cycle_runs(default_scenario, tmp_path):
    # Turned 0.5 rad towards the pile the unloading pose needs a tighter turn than 7.9 m (docs/operation.md).
    unreachable = TruckPose(NOMINAL.x, NOMINAL.y, NOMINAL.yaw + 0.5)
    run_shift(_job(default_scenario, [unreachable, NOMINAL]), tmp_path)
    rows = read_rows(tmp_path / "cycles.csv")
    assert rows[0]["status"] == "skipped"
    assert "no plan up to N = 100" in rows[0]["skip_reason"]
    assert rows[0]["skip_reason"].startswith("truck at (2.70, 12.20, yaw 3.642), unloading pose (")
    assert rows[0]["confirmed_unreachable"] is True
    # The machine stood where it was while the planner tried: the plan's stated latency, booked as a wait.
    assert rows[0]["plan_wait_s"] > 0.0 and rows[0]["cycle_time_s"] == rows[0]["plan_wait_s"]
    assert rows[1]["status"] == "completed"
    assert rows[1]["t_start_s"] == pytest.approx(rows[0]["plan_wait_s"])


def test_a_new_cycle_puts_the_moved_truck_in_force_for_the_supervisor(default_scenario, default_plan):
    diagram, systems = build_loading_cycle(default_scenario, default_plan, plant="kinematic")
    context = diagram.CreateDefaultContext()
    source_ctx = systems.source.GetMyMutableContextFromRoot(context)
    placed = place_truck(default_scenario, MOVED)
    before = systems.source.GetOutputPort("revision").Eval(source_ctx)[0]
    systems.source.begin_cycle(source_ctx, default_plan, placed)
    truck = [
        r
        for r in systems.supervisor.obstacles_in_force(systems.supervisor.GetMyContextFromRoot(context))
        if r.name == "truck"
    ]
    assert [tuple(truck[0].center), truck[0].yaw] == [(MOVED.x, MOVED.y), MOVED.yaw]
    assert systems.source.GetOutputPort("revision").Eval(source_ctx)[0] == before + 1  # releases a latched stop
    with pytest.raises(ValueError, match="t0"):
        systems.source.begin_cycle(source_ctx, default_plan.__class__(**{**default_plan.__dict__, "t0": 4.0}), placed)


def test_the_trackers_clearance_rows_follow_the_moved_truck_in_a_shift(default_scenario, default_plan):
    """With ``mpc.obstacle_rows`` a shift runs (it was refused) and the tracker's ``obstacles`` input is
    the site in force, the truck a new cycle placed; without the rows the input is left unconnected
    (the core's own, unused)."""
    rows = CycleSettings(mpc=MpcSettings(obstacle_rows=True, obstacle_rows_model="outline"))
    assert checked_job(
        ShiftJob(default_scenario, [NOMINAL], plant="kinematic", settings=rows)
    ).settings.mpc.obstacle_rows
    diagram, systems = build_loading_cycle(default_scenario, default_plan, plant="kinematic", settings=rows)
    context = diagram.CreateDefaultContext()
    systems.source.begin_cycle(
        systems.source.GetMyMutableContextFromRoot(context), default_plan, place_truck(default_scenario, MOVED)
    )
    port = systems.tracker.GetInputPort("obstacles")
    truck = [r for r in port.Eval(systems.tracker.GetMyContextFromRoot(context)) if r.name == "truck"]
    assert [tuple(truck[0].center), truck[0].yaw] == [(MOVED.x, MOVED.y), MOVED.yaw]
    diagram, systems = build_loading_cycle(default_scenario, default_plan, plant="kinematic")
    tracker_context = systems.tracker.GetMyContextFromRoot(diagram.CreateDefaultContext())
    assert not systems.tracker.GetInputPort("obstacles").HasValue(tracker_context)


def test_an_unconnected_supervisor_keeps_its_constructor_obstacles(default_scenario):
    sup = SafetySupervisor(default_scenario.rectangles(), default_scenario.vehicle, 0.2)
    assert sup.obstacles_in_force(sup.CreateDefaultContext()) == default_scenario.rectangles()


def test_the_payload_is_loaded_and_dumped_by_events_in_the_context(default_scenario):
    plant = make_highfidelity_plant(default_scenario.vehicle, payload_until_s=20.0)
    context = plant.CreateDefaultContext()
    full = plant.params.mass.payload_mass
    assert plant.GetOutputPort("payload_mass").Eval(context)[0] == full
    plant.set_payload_until(context, -100.0)  # dumped long ago
    assert plant.GetOutputPort("payload_mass").Eval(context)[0] == 0.0
    plant.set_payload_until(context, math.inf)  # loaded, until it is dumped
    context.SetTime(1e4)
    assert plant.GetOutputPort("payload_mass").Eval(context)[0] == full
    with pytest.raises(ValueError, match="NaN"):
        plant.set_payload_until(context, math.nan)


def test_the_point_mass_energy_of_a_speed_up_and_stop_is_its_kinetic_energy():
    t = np.linspace(0.0, 10.0, 10_001)
    v = 2.0 * np.sin(np.pi * t / 10.0)  # 0 -> 2 m/s -> 0
    m = np.full(len(t), 20_000.0)
    trac, brake = energy_kj(t, v, None, m)
    assert trac == pytest.approx(0.5 * 20_000.0 * 4.0 / 1e3, rel=2e-3)
    assert brake == pytest.approx(trac, rel=2e-3)
    # On a coarse, jerky log the work is still the kinetic energy's change, to round-off: rest to rest,
    # traction and braking are equal, and up to a speed, traction less braking is m v^2 / 2.
    rng = np.random.default_rng(4)
    tc = np.arange(41) * 0.25
    vc = np.concatenate([[0.0], rng.uniform(-2.5, 2.5, 39), [0.0]])
    trac, brake = energy_kj(tc, vc, None, np.full(41, 20_000.0))
    assert trac == pytest.approx(brake, rel=1e-12) and trac > 0.0
    trac, brake = energy_kj(tc[:21], vc[:21], None, np.full(21, 20_000.0))
    assert trac - brake == pytest.approx(0.5 * 20_000.0 * vc[20] ** 2 / 1e3, rel=1e-12)
    forces = np.column_stack([np.full(len(t), 1000.0), np.zeros(len(t))])  # 1 kN along ~12.7 m
    assert energy_kj(t, v, forces, m)[0] == pytest.approx(1000.0 * np.trapezoid(v, t) / 1e3, rel=1e-3)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--plant", "rigid"], "invalid choice"),
        (["--speed-margin", "0.7", "--truck-region", "0", "3", "10", "13"], "--speed-margin: speed_margin: must be in"),
        (["--truck-region", "0", "1", "5", "4", "--truck-yaw-range", "0.5"], "--truck-region: region: must be"),
        (["--truck-region", "0", "3", "10", "13", "--truck-yaw-range", "4"], "--truck-yaw-range"),
        (["--scenario", "paper"], "no truck_placement region"),
        (["--resume", "--truck-region", "2", "5", "11", "14"], "holds no shift to resume"),
    ],
)
def test_operate_refuses_bad_input_naming_it(argv, message, tmp_path, capsys):
    try:
        code = main(["operate", "--cycles", "2", "--out", str(tmp_path / "o"), *argv])
    except SystemExit as e:  # argparse's own refusals
        code = e.code
    assert code == 2
    assert not (tmp_path / "o").exists()
    assert message in capsys.readouterr().err


def test_operate_refuses_a_folder_that_holds_a_shift(tmp_path, capsys):
    (tmp_path / "cycles.csv").write_text("x\n")
    code = main(["operate", "--cycles", "1", "--truck-region", "2", "5", "11", "14", "--out", str(tmp_path)])
    assert code == 2
    assert "pass --resume" in capsys.readouterr().err


def test_operate_needs_as_many_poses_as_cycles(tmp_path, capsys):
    poses = tmp_path / "poses.yaml"
    poses.write_text("poses:\n  - {x: 2.7, y: 12.2, yaw: 3.14}\n")
    assert main(["operate", "--cycles", "2", "--truck-poses", str(poses), "--out", str(tmp_path / "o")]) == 2
    assert "1 poses for --cycles 2" in capsys.readouterr().err


def test_validate_prints_the_truck_placement(default_scenario):
    import dataclasses

    from wl_drake.site import describe_scenario
    from wl_drake.site.scenario import TruckPlacement

    bare = dataclasses.replace(default_scenario, truck_placement=TruckPlacement())
    assert "truck placement" not in describe_scenario(bare)
    placed = dataclasses.replace(default_scenario, truck_placement=TruckPlacement([-1.5, 2.5, 16.5, 19.5], 0.4))
    assert "truck placement: centre in x [-1.5, 2.5] m, y [16.5, 19.5] m, yaw +-0.4 rad" in describe_scenario(placed)


@pytest.mark.slow  # two halves of N = 100 planned
def test_a_start_a_few_centimetres_inside_the_safety_distance_plans_when_it_regains_it(default_scenario):
    """A machine stops where its tracker let it: 0.25 m nearer the pile than the loading pose, the
    front axle is inside the 1 m safety distance; the half regains it over its first knots."""
    from wl_drake.planning import plan_half, point_clearances
    from wl_drake.planning.plan import REGAIN_KNOTS, regain_floor, verify_half

    sc = default_scenario
    start = np.asarray(sc.loading_pose, float) + [0.25, 0.0, 0.0, 0.0]
    c0 = float(point_clearances(start[None], sc.vehicle, sc.rectangles()).min())
    assert 0.8 < c0 < sc.safety_distance
    points = PlannerOptions(collision_model="points")  # the regain of the point model's safety distance
    args = (
        "pile_to_truck",
        start,
        sc.unloading_pose,
        100,
        0.2,
        sc.vehicle,
        sc.rectangles(),
        sc.safety_distance,
        points,
    )
    with pytest.raises(PlanningError, match="Local infeasibility"):  # x_1 = x_0 at rest: inside D
        plan_half(*args)
    half = plan_half(*args, regain=True)
    check = verify_half(
        half, start, sc.unloading_pose, sc.vehicle, sc.rectangles(), sc.safety_distance, start_clearance=c0
    )
    assert check.violations() == []
    knots = point_clearances(half.x, sc.vehicle, sc.rectangles()).reshape(len(half.x), -1).min(axis=1)
    floor = regain_floor(c0, sc.safety_distance, half.N)
    assert np.all(knots >= floor - 1e-3)
    assert np.all(knots[REGAIN_KNOTS + 1 : -1] >= sc.safety_distance - 1e-3)  # D held past the ramp


def test_a_snapshot_names_the_value_it_cannot_copy_and_restores_the_rest(default_scenario):
    plant = make_multibody_plant(default_scenario.vehicle, payload_until_s=20.0)
    context = plant.CreateDefaultContext()
    snap = pickle.loads(pickle.dumps(take_snapshot(context)))
    assert [v.type_name for v in snap.abstract if isinstance(v, NotCopied)] == [
        "drake::Value<drake::multibody::internal::DiscreteStepMemory>"
    ]
    plant.set_payload_until(context, -100.0)
    restore_snapshot(context, snap)
    assert plant.payload_until(context) == 20.0
    assert (
        plant.model.payload.get_mass(plant.GetSubsystemContext(plant.model.plant, context))
        == plant.params.bodies.payload_mass
    )


@pytest.mark.slow  # plans a shift cycle's two shortest halves
def test_a_speed_margin_plans_below_the_limits(default_scenario):
    sc, m = default_scenario, 0.2
    cp = planning.plan_shift_cycle(
        sc, NOMINAL, sc.loading_pose, 0.0, cfg=PlannerOptions(), settings=replace(SHIFT, speed_margin=m)
    )
    assert cp.plan is not None and cp.plan.vehicle == asdict(sc.vehicle)  # the machine's, for the trackers
    p = sc.vehicle
    fastest = max(float(np.abs(h.u[:, 0]).max()) for h in cp.plan.halves)
    steepest = max(float(np.abs(np.diff(h.u[:, 0])).max()) / h.Ts for h in cp.plan.halves)
    assert fastest <= (1 - m) * p.v_max + 1e-6 and steepest <= (1 - m) * p.a_max + 1e-6
    # The margin is what binds: the halves are the shortest at the reduced speed rate.
    assert steepest > 0.95 * (1 - m) * p.a_max


def test_a_half_that_does_not_plan_with_the_margin_is_planned_at_the_limits(default_scenario, monkeypatch):
    p = default_scenario.vehicle
    calls = []

    def fake(name, a, b, Ts, vehicle, *args, **kw):
        calls.append(vehicle.v_max)
        if vehicle.v_max < p.v_max or kw.get("n_max") == 1:
            raise PlanningError(f"no plan at v_max {vehicle.v_max:g}")
        return "found"

    monkeypatch.setattr(planning, "plan_half_shortest", fake)
    limits = [replace(p, v_max=0.8 * p.v_max, a_max=0.8 * p.a_max), p]
    assert (
        planning.shortest_half("h", None, None, 0.2, limits, [], 1.0, None, 100, None, regain=False, outline=0.5)
        == "found"
    )
    assert calls == [0.8 * p.v_max, p.v_max]
    with pytest.raises(PlanningError, match=f"v_max {p.v_max:g}"):  # the machine's limits' reason
        planning.shortest_half("h", None, None, 0.2, limits, [], 1.0, None, 1, None, regain=False, outline=0.5)


def test_a_cycle_after_a_stopped_one_keeps_only_its_own_stops(default_scenario, default_plan):
    """The supervisor's record of a stop latched in the last cycle is not this cycle's: the metrics of a
    cycle that began after it track to its end (they found no sample before, and raised)."""
    from wl_drake.analysis import compute_metrics
    from wl_drake.control import SafeStop
    from wl_drake.sim.shift.driver import stops_of_cycle
    from wl_drake.sim.simulate import RunResult

    h = default_plan.halves[0]
    k = len(h.t)
    old = SafeStop(-5.0, (0.0, 0.0, 0.0, 0.0), 0.1, "predicted clearance below the stop margin")
    result = RunResult(
        t=h.t.copy(), x=h.x.copy(), speed=h.u[:, 0].copy(), u_cmd=h.u.copy(), x_ref=h.x.copy(),
        step_times=np.zeros(k), step_success=np.ones(k, bool), step_status=["Success"] * k,
        step_injected=np.zeros(k, bool), step_t=h.t.copy(), step_u=h.u.copy(), wall_time_s=0.0,
        sim_time_s=float(h.t[-1]), safe_stop_t=old.t, safe_stop_reason=old.reason, safe_stops=[old],
    )  # fmt: skip
    with pytest.raises(ValueError):  # what the shift's row met: the tracking ended before the cycle
        compute_metrics(result, default_plan, default_scenario)
    mine = stops_of_cycle(result, 0.0)
    assert not mine.safe_stopped and mine.safe_stops == [] and math.isnan(mine.safe_stop_t)
    m = compute_metrics(mine, default_plan, default_scenario)
    assert m["status"] == "completed" and m["max_tracking_error_m"] < 1e-9
    own = replace(result, safe_stop_t=3.0, safe_stops=[old, replace(old, t=3.0)])
    kept = stops_of_cycle(own, 0.0)
    assert kept.safe_stopped and kept.safe_stop_t == 3.0 and [st.t for st in kept.safe_stops] == [3.0]
