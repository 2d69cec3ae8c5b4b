"""PlannedTrajectory and the nominal window the trackers preview."""

import numpy as np

from wl_drake.plan import Plan, PlanHalf, driving_direction
from wl_drake.trajectory_source import PlannedTrajectory, nominal_window, reference_at


def _plan(N=10, Ts=0.2):
    halves = []
    for h in range(2):
        x = np.zeros((N + 1, 4))
        x[:, 0] = np.arange(N + 1) + 100 * h
        u = np.zeros((N + 1, 2))
        u[1:N, 0] = np.linspace(-1, 1, N - 1)
        halves.append(PlanHalf(f"h{h}", np.arange(N + 1) * Ts, x, u, driving_direction(u[:, 0])))
    return Plan("s", "sha", Ts, N, {}, halves)


def test_knots_are_held_and_halves_switch_by_the_clock():
    plan = _plan()
    x, u = reference_at(plan, 0.0)
    assert x[0] == 0
    assert reference_at(plan, 0.39)[0][0] == 1  # knot 1 held over [0.2, 0.4)
    assert reference_at(plan, 0.4)[0][0] == 2  # knot boundary exactly at k Ts
    assert reference_at(plan, 2.0)[0][0] == 100  # t = N Ts: first knot of half 2
    x_end, u_end = reference_at(plan, 50.0)
    assert x_end[0] == 110 and np.all(u_end == 0)  # at rest at the final pose after the end


def test_window_stays_in_its_half_and_rests_past_the_end():
    plan = _plan()
    w = nominal_window(plan, 1.6, 5)  # knot 8 of half 1
    assert w.half == 0 and w.knot == 8
    np.testing.assert_array_equal(w.x[:, 0], [8, 9, 10, 10, 10, 10])
    assert np.all(w.u[2:] == 0)
    assert np.all(w.direction[2:] == w.direction[1])


def test_driving_direction_rest_takes_next_moving_knot():
    v = np.array([0, 0, -1, -1, 0, 0, 1, 1, 0])
    np.testing.assert_array_equal(driving_direction(v), [-1, -1, -1, -1, 1, 1, 1, 1, 1])


def test_system_outputs():
    plan = _plan()
    src = PlannedTrajectory(plan)
    ctx = src.CreateDefaultContext()
    ctx.SetTime(0.45)
    assert src.GetOutputPort("x_ref").Eval(ctx)[0] == 2
    assert src.GetOutputPort("u_ref").Eval(ctx).shape == (2,)
    assert src.GetOutputPort("plan").Eval(ctx) is plan
