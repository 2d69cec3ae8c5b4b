"""PlanSource and the nominal window the trackers preview."""

from dataclasses import replace

import numpy as np
import pytest

from wl_drake.control import PlanPreview, PlanSource, nominal_window, payload_index, reference_at
from wl_drake.planning import AHEAD_NAME, HALF_NAMES, RETURN_NAME, Plan, PlanHalf, driving_direction

pytestmark = pytest.mark.unit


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
    src = PlanSource(plan)
    ctx = src.CreateDefaultContext()
    ctx.SetTime(0.45)
    assert src.GetOutputPort("x_ref").Eval(ctx)[0] == 2
    assert src.GetOutputPort("u_ref").Eval(ctx).shape == (2,)
    served = src.GetOutputPort("plan").Eval(ctx)  # the plan in force, from the Context (a copy of it)
    for a, b in zip(served.halves, plan.halves):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)


def test_plan_preview_windows_equal_nominal_windows():
    """Every window of the padded preview is nominal_window's, value for value, including
    at the switch between halves and past the end of the cycle."""
    from wl_drake.model import ActuatorModel, VehicleParams, rear_to_front

    plan = _plan()
    plan.halves[1].u[3:7, 1] = 0.1
    p = VehicleParams()
    model = ActuatorModel.lag(0.5, plan.Ts)
    alpha = model.speed.b[0]
    for H in (1, 3, 10, 14):
        preview = PlanPreview(plan, H, p, (model, model))
        for t in np.arange(0.0, 5.0, 0.1):
            a, b = preview.window(t), nominal_window(plan, t, H)
            assert (a.half, a.knot) == (b.half, b.knot), t
            for name in ("x", "u", "direction", "u_end"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{name} t={t} H={H}")
            np.testing.assert_allclose(a.x_front, rear_to_front(b.x.T, p).T, rtol=0, atol=1e-12)
            v_next = np.append(b.u[1:, 0], b.u_end[0])
            np.testing.assert_allclose(a.u_ref[:, 0], b.u[:, 0] + (v_next - b.u[:, 0]) / alpha, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(a.u_ref[:, 1], b.u[:, 1])


def test_error_frame_is_the_same_from_a_preview():
    """error_frame uses the preview's precomputed front states and commands when present."""
    from wl_drake.control import MpcSettings, error_frame
    from wl_drake.model import ActuatorModel, VehicleParams

    plan = _plan()
    p, st = VehicleParams(), MpcSettings()
    model = ActuatorModel.lag(st.lag_time_constant_s, plan.Ts)
    preview = PlanPreview(plan, st.horizon, p, (model, model))
    rng = np.random.default_rng(0)
    fronts = set()
    for t in (0.0, 0.6, 1.0, 1.8, 2.4, 3.0):
        x = reference_at(plan, t)[0] + rng.normal(scale=0.1, size=4)
        a = error_frame(preview.window(t), x, st, p, plan.Ts, 0.3, model)
        b = error_frame(nominal_window(plan, t, st.horizon), x, st, p, plan.Ts, 0.3, model)
        assert a.front == b.front
        fronts.add(a.front)
        for name in ("x_nom", "x_meas", "x_e0", "u_nom", "u_lin"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12, err_msg=f"{name} t={t}")
    assert fronts == {True, False}  # both representations were compared


def _named(names, N=10, Ts=0.2):
    plan = _plan(N, Ts)
    halves = [replace(plan.halves[i % 2], name=n) for i, n in enumerate(names)]
    return replace(plan, halves=halves)


@pytest.mark.parametrize(
    "names, payloads",
    [
        (HALF_NAMES, [0, 1]),  # a cycle: loaded to the truck, empty back
        ([RETURN_NAME], [1]),  # a return to the pile: one half, empty
        ([AHEAD_NAME, RETURN_NAME], [1, 1]),  # its K-turn: both empty
        (["h0", "h1"], [0, 1]),  # halves of other names: by their index
    ],
)
def test_each_half_is_tracked_with_its_own_payload(names, payloads):
    """The payload is the half's, not its index's: a return after a cycle is driven empty, though it is
    half 0 of its plan; the preview's nominal commands are of the model of that payload."""
    from wl_drake.model import ActuatorModel, VehicleParams

    plan = _named(names)
    assert [payload_index(plan, h) for h in range(len(names))] == payloads
    loaded, empty = ActuatorModel.lag(0.5, plan.Ts), ActuatorModel.lag(0.2, plan.Ts)
    preview = PlanPreview(plan, 4, VehicleParams(), (loaded, empty))
    for h, payload in enumerate(payloads):
        t = plan.half_start(h) + 0.4
        assert nominal_window(plan, t, 4).payload == preview.window(t).payload == payload
        model = (loaded, empty)[payload]
        w = preview.window(t)
        v_next = np.append(w.u[1:, 0], w.u_end[0])
        alpha = model.speed.b[0]
        np.testing.assert_allclose(w.u_ref[:, 0], w.u[:, 0] + (v_next - w.u[:, 0]) / alpha, rtol=0, atol=1e-12)
