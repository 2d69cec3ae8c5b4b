"""A return to the pile after a cycle that ended short of it (wl_drake/sim/shift/recovery.py), driven in
the shift's own diagram on the kinematic plant, and booked in the cycle's row."""

import math

import numpy as np
import pytest

import wl_drake.analysis.shift.runner as shift_runner
from wl_drake.analysis.shift import run_shift
from wl_drake.analysis.shift.rows import with_recovery
from wl_drake.planning import RETURN_NAME, cusp_indices
from wl_drake.sim.shift import ShiftJob, ShiftLoop, checked_job
from wl_drake.sim.shift.recovery import Recovery, return_if_short
from wl_drake.sim.snapshot import load_object
from wl_drake.site.truck import TruckPose
from wl_drake.store import STATE_NAME
from wl_drake.store.shift_files import read_rows

pytestmark = pytest.mark.loop

NOMINAL = TruckPose(2.7, 12.2, math.pi)
MOVED = TruckPose(2.2, 12.7, 3.0)


@pytest.fixture(scope="module")
def stopped_short(default_scenario, default_plan):
    """The shift's loop after the default plan ended with the machine standing at half 1's cusp (where
    a stop on the way back leaves it), and what the return then did."""
    job = checked_job(ShiftJob(default_scenario, [NOMINAL], plant="kinematic"))
    loop = ShiftLoop(job, default_plan, default_scenario)
    h = default_plan.halves[1]
    cusp = np.array(h.x[int(cusp_indices(h.u[:, 0])[0])], float)
    loop.systems.plant.set_initial_state(loop.plant_ctx, cusp, 0.0)
    loop.root.SetTime(default_plan.end_time)  # the plan in force has ended
    recovery = return_if_short(loop, job, default_plan, default_scenario)
    return job, loop, cusp, recovery


def test_a_machine_stopped_short_of_the_pile_is_driven_back_to_the_loading_pose(
    stopped_short, default_scenario, default_plan
):
    job, loop, cusp, rec = stopped_short
    goal = np.asarray(default_scenario.loading_pose, float)
    assert rec is not None and rec.status == "done", rec
    assert rec.distance_m == pytest.approx(float(np.hypot(*(cusp[:2] - goal[:2]))))
    t, x = loop.measured()
    assert np.hypot(*(x[:2] - goal[:2])) <= job.shift.return_distance_m
    # Judged by the outline at every logged sample, as a cycle: clear of every obstacle, no stop.
    assert rec.collisions == 0 and rec.min_frame_clearance_m > 0.0 and rec.safe_stops == 0
    # Its time is simulated, from the plan's end: the stated latency per half tried, then the return's
    # plan to its end.
    back = loop.systems.source.plan_in_force(loop.source_ctx)
    assert t == pytest.approx(back.end_time) and back.t0 == pytest.approx(t - back.halves[0].N * back.Ts)
    t_end = default_plan.end_time
    assert rec.duration_s == pytest.approx(t - t_end)
    tries = (back.t0 - t_end) / job.shift.return_latency_s
    assert tries == pytest.approx(round(tries)) and 1 <= round(tries) <= 4


def test_the_machine_is_held_where_its_return_is_planned_from(stopped_short):
    """While the return is planned the machine stands where it was measured (the cycle's plan ended
    elsewhere: tracked on, it drove 0.29 m towards its end during the wait, 2026-12-24), its wait logged
    and judged with the return, and the return starts where it stands."""
    job, loop, cusp, rec = stopped_short
    (wait, _), (back, _) = rec.driven
    assert np.abs(wait.x - cusp).max() < 0.01 and np.abs(wait.speed).max() < 0.01
    assert wait.t[-1] == pytest.approx(back.t[0], abs=1e-6)
    np.testing.assert_allclose(back.x[0], cusp, atol=0.01)
    assert [h.name for h in loop.systems.source.plan_in_force(loop.source_ctx).halves][-1] == RETURN_NAME


def test_a_machine_at_the_pile_is_not_driven_back(stopped_short, default_scenario, default_plan):
    job, loop, _, _ = stopped_short
    # The return's plan ends at the loading pose, where the machine now stands.
    assert return_if_short(loop, job, default_plan, default_scenario) is None


def test_the_return_is_booked_in_the_cycles_row(stopped_short):
    row = {"cycle_time_s": 50.0, "collisions": 0, "safe_stops": 2, "planning_wall_s": 1.0, "status": "safe_stopped"}
    row.update(min_frame_clearance_m=0.4, replans=1, replan_failures=0, traction_work_kj=100.0, braking_work_kj=80.0)
    rec = Recovery("done", 4.6, 14.0, "", 0.3, 0, 0, 0.5)
    booked = with_recovery(row, rec)
    assert booked["cycle_time_s"] == 64.0 and booked["recovery"] == "done" and booked["recovery_s"] == 14.0
    assert booked["min_frame_clearance_m"] == 0.3 and booked["status"] == "safe_stopped"
    assert with_recovery(row, Recovery("done", 4.6, 14.0, "", -0.1, 3, 0))["status"] == "collided"
    assert with_recovery(row, Recovery("done", 4.6, 14.0, "", -0.1, 3, 0))["collisions"] == 3
    # A completed cycle whose return stopped short again has not brought the machine back.
    done = {**row, "status": "completed"}
    assert with_recovery(done, Recovery("stopped", 4.6, 14.0, "ended 3 m ...", 0.3, 0, 1))["status"] == "safe_stopped"
    assert with_recovery(done, Recovery("done", 4.6, 14.0, "", 0.3, 0, 0))["status"] == "completed"
    none = with_recovery(row, None)
    assert none["recovery"] == "" and none["cycle_time_s"] == 50.0
    # What the machine did after the cycle (the wait, the return) is the cycle's energy and replans: on the
    # kinematic plant, the point mass's work, its traction at least the kinetic energy it reached.
    job, _, _, driven = stopped_short
    mass = job.settings.highfidelity.mass.operating_mass
    booked = with_recovery(row, driven, mass)
    v_top = max(float(np.abs(r.speed).max()) for r, _ in driven.driven)
    assert booked["traction_work_kj"] - 100.0 >= 0.5 * mass * v_top**2 / 1e3 * 0.99
    assert booked["braking_work_kj"] > 80.0
    replans = [r for result, _ in driven.driven for r in result.replans]
    assert booked["replans"] == 1 + sum(r.success for r in replans)


@pytest.mark.slow  # two free-time cycles planned and driven, a return between them, interrupted and resumed
def test_a_shift_returns_after_a_cycle_that_ended_short_books_it_and_resumes_warm_from_the_cycle(
    default_scenario, tmp_path
):
    """The first cycle is made to end at half 1's cusp (the machine put there after it ran, as a stop on
    the way back leaves it): the shift drives back, books the return in the cycle's row, saves the cycle's
    plan (not the return's, in force) as the next cycle's warm start, and the next cycle completes."""
    job = ShiftJob(default_scenario, [NOMINAL, MOVED], plant="kinematic")
    ran = ShiftLoop.run_cycle

    def stopped_at_the_cusp(self, plan, work):
        run = ran(self, plan, work)
        if not self.ran_before:  # the first cycle only
            self.ran_before.append(plan)
            h = plan.halves[1]
            cusp = np.array(h.x[int(cusp_indices(h.u[:, 0])[0])], float)
            self.systems.plant.set_initial_state(self.plant_ctx, cusp, 0.0)
        return run

    booked = shift_runner._FolderBook.booked

    def then_interrupted(self, k, row, state):
        booked(self, k, row, state)
        raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ShiftLoop, "ran_before", [], raising=False)
        mp.setattr(ShiftLoop, "run_cycle", stopped_at_the_cusp)
        mp.setattr(shift_runner._FolderBook, "booked", then_interrupted)
        with pytest.raises(KeyboardInterrupt):
            run_shift(job, tmp_path)
    saved = load_object(tmp_path / STATE_NAME)
    (row,) = read_rows(tmp_path / "cycles.csv")
    assert row["recovery"] == "done" and row["recovery_distance_m"] > 2.0 and row["collisions"] == 0
    assert row["cycle_time_s"] >= row["recovery_s"] + 30.0  # the cycle's own time and the return's
    assert [h.name for h in saved.last_cycle.halves] == ["pile_to_truck", "truck_to_pile"]
    assert saved.plan.halves[-1].name == RETURN_NAME  # in force: the return
    run_shift(job, tmp_path, resume=True)
    rows = read_rows(tmp_path / "cycles.csv")
    assert [r["status"] for r in rows] == ["completed", "completed"] and not rows[1]["recovery"]
    assert rows[1]["mean_error_m"] < 0.2
