"""The three MPC trackers (paper Sec. 3): port contract, the QP against closed forms,
zero-error fixed point, representation switch, rate bounds and fault handling."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from wl_drake.control import (
    ErrorDynamics,
    FaultInjection,
    LinearMpcQp,
    LpvMpc,
    LtiSettings,
    MpcSettings,
    NominalWindow,
    QpSettings,
    error_frame,
    make_tracker,
    nominal_window,
    shipped_model,
    use_front,
)
from wl_drake.model import ActuatorModel
from wl_drake.model.kinematics import VehicleParams, jacobians_front, jacobians_rear, rear_to_front
from wl_drake.optim import augment

pytestmark = pytest.mark.unit

CONTROLLERS = ("lpv", "lti", "nl")


@pytest.fixture(scope="module")
def scenario_plan(paper_scenario, paper_plan):
    """The paper's site and its point-model plan (planned once per session, tests/conftest.py): the knots
    these tests pick (articulation off its bound, both directions) are that plan's."""
    return paper_scenario, paper_plan


def _t(plan, half, k):
    return half * plan.half_duration + k * plan.Ts


def _context(tracker, plan, t, x_meas, u_last=(0.0, 0.0), speed=0.0):
    """A tracker context at time t with fixed inputs and the held command ``u_last``."""
    ctx = tracker.CreateDefaultContext()
    ctx.SetTime(t)
    tracker.GetInputPort("state").FixValue(ctx, np.asarray(x_meas, float))
    tracker.GetInputPort("speed").FixValue(ctx, np.array([speed]))
    tracker.GetInputPort("plan").FixValue(ctx, AbstractValue.Make(plan))
    xd = ctx.get_mutable_discrete_state(0)
    v = xd.get_value().copy()
    v[:2] = u_last
    xd.SetFromVector(v)
    return ctx


def _step(tracker, plan, t, x_meas, u_last=(0.0, 0.0), speed=0.0):
    """One periodic update; returns the new command [v_ref, gdot_cmd] and the step's record."""
    ctx = _context(tracker, plan, t, x_meas, u_last, speed)
    values = tracker.EvalUniquePeriodicDiscreteUpdate(ctx)
    return values.get_vector(0).get_value()[:2].copy(), tracker.last_step(values)


def _update(tracker, plan, t, x_meas, u_last=(0.0, 0.0), speed=0.0):
    """One periodic update; returns the new command [v_ref, gdot_cmd]."""
    return _step(tracker, plan, t, x_meas, u_last, speed)[0]


# ---------------------------------------------------------------------------
# Port contract
# ---------------------------------------------------------------------------

EXPECTED_INPUTS = [
    ("state", 4, True),
    ("speed", 1, True),
    ("plan", None, False),
    ("estimate", 4, True),
    ("obstacles", None, False),
]
"""The estimate port: the lag model's speed state and the three disturbances (kinematic default); the
obstacles port: the site in force, for the clearance rows."""
EXPECTED_OUTPUTS = [("u_cmd", 2), ("v_ref", 1), ("articulation_rate_cmd", 1), ("step_info", 7)]


def _ports(tracker):
    ins = []
    for i in range(tracker.num_input_ports()):
        p = tracker.get_input_port(i)
        vec = p.get_data_type().name == "kVectorValued"
        ins.append((p.get_name(), p.size() if vec else None, vec))
    outs = [
        (tracker.get_output_port(i).get_name(), tracker.get_output_port(i).size())
        for i in range(tracker.num_output_ports())
    ]
    return ins, outs


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_port_contract_and_period(controller, scenario_plan):
    s, plan = scenario_plan
    tracker = make_tracker(controller, MpcSettings(), s.vehicle, plan.Ts)
    assert tracker.get_name() == "tracker"
    ins, outs = _ports(tracker)
    assert ins == EXPECTED_INPUTS
    assert outs == EXPECTED_OUTPUTS
    ev = tracker.GetUniquePeriodicDiscreteUpdateAttribute()
    assert ev is not None
    assert ev.period_sec() == pytest.approx(plan.Ts, abs=1e-15)
    assert ev.offset_sec() == 0.0

    # In simulation the commands change only at multiples of Ts: hold a measured
    # state off the plan so that each update gives a new command.
    Ts = plan.Ts
    t0 = _t(plan, 0, 60)
    x_meas = nominal_window(plan, t0, 1).x[0] + np.array([0.0, 0.3, 0.05, 0.0])
    ctx = _context(tracker, plan, t0, x_meas, u_last=plan.halves[0].u[59])
    sim = Simulator(tracker, ctx)
    sim.Initialize()
    sub = 4
    times, cmds, step_t = [], [], []
    for j in range(1, 5 * sub + 1):
        sim.AdvanceTo(t0 + j * Ts / sub - 1e-9)  # just before each quarter step
        times.append(sim.get_context().get_time())
        cmds.append(tracker.GetOutputPort("u_cmd").Eval(sim.get_context()).copy())
        step_t.append(tracker.last_step(sim.get_context()).t)
    cmds = np.array(cmds)
    # the held u_cmd equals v_ref / articulation_rate_cmd
    c = sim.get_context()
    np.testing.assert_array_equal(
        tracker.GetOutputPort("u_cmd").Eval(c),
        [tracker.GetOutputPort("v_ref").Eval(c)[0], tracker.GetOutputPort("articulation_rate_cmd").Eval(c)[0]],
    )
    # samples sub*j .. sub*j + sub-1 lie inside period j (the last one just before the
    # next update): the command is constant over each
    for j in range(5):
        block = cmds[sub * j : sub * (j + 1)]
        assert np.all(block == block[0]), f"command changed inside period {j}"
    changes = [j for j in range(1, len(cmds)) if np.any(cmds[j] != cmds[j - 1])]
    assert changes, "the command never changed"
    for j in changes:  # a change is only seen across an update instant
        assert j % sub == 0
    rec_t = np.unique(step_t)  # the step held in the Context: one per period
    np.testing.assert_allclose(rec_t, t0 + Ts * np.arange(len(rec_t)), atol=1e-9)
    assert len(rec_t) == 5


# ---------------------------------------------------------------------------
# The QP against closed forms
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("weights", ["paper", "smooth"])
def test_single_step_qp_matches_closed_form(weights):
    """N = 1, straight nominal (theta = gamma = 0, v* = 1): u = -(B'WB + R + R_d)^-1 (B'W A x_e0 + R_d du)
    with the input-rate weight R_d (zero with the paper's weights) and du = u* - u(-1)."""
    p = VehicleParams()
    Ts = 0.2
    st = MpcSettings(horizon=1, formulation="paper", prediction_model="none", weights=weights, R_rate=[3.0, 2.0])
    qp = LinearMpcQp(st, p, Ts)
    # Hand-written Jacobians of f_rear at theta = gamma = 0, v = 1, gdot = 0:
    # xdot = v, ydot = v theta, thetadot = (v gamma - L_f gdot) / (L_r + L_f), gammadot = gdot.
    den = p.L_r + p.L_f
    dfdx = np.zeros((4, 4))
    dfdx[1, 2] = 1.0
    dfdx[2, 3] = 1.0 / den
    dfdu = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, -p.L_f / den], [0.0, 1.0]])
    jA, jB = jacobians_rear(np.zeros(4), np.array([1.0, 0.0]), p)
    np.testing.assert_allclose(jA, dfdx, atol=1e-15)
    np.testing.assert_allclose(jB, dfdu, atol=1e-15)
    A = np.eye(4) + Ts * dfdx
    B = Ts * dfdu
    x_e0 = np.array([0.0, 0.05, -0.01, 0.005])  # small lateral error
    W = np.diag(st.terminal_weight())  # N = 1: x_e(1) is the terminal state
    R = np.diag(st.input_weight)
    Rd = np.diag(st.rate_weight)
    assert np.any(Rd) == (weights == "smooth")
    u_last = np.array([0.8, 0.02])
    du = np.array([1.0, 0.0]) - u_last
    u_closed = -np.linalg.solve(B.T @ W @ B + R + Rd, B.T @ W @ A @ x_e0 + Rd @ du)
    sol = qp.solve(x_e0, A[None], B[None], np.array([[1.0, 0.0]]), np.zeros(2), u_last)
    assert sol.success, sol.status
    assert sol.slack_max < 1e-8
    # the premise: constraints inactive
    assert np.all(np.abs(np.array([1.0, 0.0]) + u_closed) < p.input_max - 0.05)
    assert abs(x_e0[3] + Ts * u_closed[1]) < p.gamma_max - 0.1
    np.testing.assert_allclose(sol.u_e[0], u_closed, rtol=0, atol=1e-6)
    assert np.abs(u_closed).max() > 1e-2  # not trivially zero


def _riccati(A, B, W, Wf, R):
    """Gains K_i of the finite-horizon LQ problem; W = 0 at i = 0 (x_e(0) given)."""
    N = len(A)
    P = Wf
    K = [None] * N
    for i in range(N - 1, -1, -1):
        K[i] = np.linalg.solve(R + B[i].T @ P @ B[i], B[i].T @ P @ A[i])
        P = (W if i > 0 else 0.0 * W) + A[i].T @ P @ (A[i] - B[i] @ K[i])
    return K


# Knots where, for the error below, input bounds and the articulation bound stay inactive
# (the test re-checks this premise on the LQ solution).
RICCATI_KNOTS = [(0, 6), (0, 30), (0, 74), (0, 90), (1, 22), (1, 58), (1, 86)]


@pytest.mark.parametrize("representation", ["rear", "front"])
def test_lpv_qp_equals_riccati_lq_when_constraints_inactive(representation, scenario_plan):
    s, plan = scenario_plan
    p, Ts = s.vehicle, plan.Ts
    st = MpcSettings(formulation="paper", representation=representation, prediction_model="none", weights="paper")
    N = st.horizon
    core = LpvMpc(st, p, Ts)
    W, Wf, R = np.diag(st.state_weight()), np.diag(st.terminal_weight()), np.diag(st.input_weight)
    dx = 1e-3 * np.array([1.0, -2.0, 1.0, -0.5])
    for half, k in RICCATI_KNOTS:
        w = nominal_window(plan, _t(plan, half, k), N)
        x_meas = w.x[0] + dx
        front = representation == "front"
        xn = rear_to_front(w.x.T, p).T if front else w.x
        xm = rear_to_front(x_meas, p) if front else x_meas
        dfdx, dfdu = (jacobians_front if front else jacobians_rear)(xn[:-1], w.u, p)
        A, B = np.eye(4) + Ts * dfdx, Ts * dfdu
        K = _riccati(A, B, W, Wf, R)
        x = xm - xn[0]
        u_lq, gam = [], []
        for i in range(N):
            u = -K[i] @ x
            u_lq.append(u)
            x = A[i] @ x + B[i] @ u
            gam.append(xn[i + 1, 3] + x[3])
        u_lq = np.array(u_lq)
        # premise: the unconstrained solution is strictly feasible
        assert np.min(p.input_max - np.abs(w.u + u_lq)) > 0.01, (half, k)
        assert p.gamma_max - np.max(np.abs(gam)) > 0.01, (half, k)
        out = core.step(w, x_meas, w.u[0])
        assert out.success, (half, k, out.status)
        assert out.front == front
        u_e = out.u_seq - w.u
        scale = np.abs(u_lq).max()
        assert scale > 1e-3
        np.testing.assert_allclose(u_e, u_lq, rtol=0, atol=1e-5 * scale, err_msg=f"half {half} knot {k}")


# ---------------------------------------------------------------------------
# Zero error gives zero correction
# ---------------------------------------------------------------------------

# knots with the planned articulation away from its bound, both driving directions
ZERO_ERROR_KNOTS = [(0, 5), (0, 80), (0, 95), (1, 5), (1, 20), (1, 60), (1, 80), (1, 95)]


@pytest.mark.parametrize("controller,kw", [("lpv", {}), ("lti", {"lti": LtiSettings(linearization="nominal")})])
def test_zero_error_gives_nominal_input_linear(controller, kw, scenario_plan):
    s, plan = scenario_plan
    tracker = make_tracker(controller, MpcSettings(**kw, prediction_model="none", weights="paper"), s.vehicle, plan.Ts)
    for half, k in ZERO_ERROR_KNOTS:
        h = plan.halves[half]
        u, rec = _step(tracker, plan, _t(plan, half, k), h.x[k], u_last=h.u[k - 1])
        np.testing.assert_allclose(u, h.u[k], rtol=0, atol=1e-6, err_msg=f"half {half} knot {k}")
        assert rec.success, rec.status


def test_zero_error_gives_nominal_input_nl_reversing(scenario_plan):
    """Reversing knots (rear-axle representation): the plan is a fixed point of NL-MPC."""
    s, plan = scenario_plan
    tracker = make_tracker("nl", MpcSettings(prediction_model="none", weights="paper"), s.vehicle, plan.Ts)
    n = 0
    for half, k in ZERO_ERROR_KNOTS:
        h = plan.halves[half]
        if h.u[k, 0] >= 0:
            continue
        n += 1
        u, rec = _step(tracker, plan, _t(plan, half, k), h.x[k], u_last=h.u[k - 1])
        np.testing.assert_allclose(u, h.u[k], rtol=0, atol=1e-4, err_msg=f"half {half} knot {k}")
        assert not rec.front
        assert rec.success, rec.status
    assert n >= 3


def test_zero_error_gives_nominal_input_nl_forward(scenario_plan):
    """Forward knots (front-axle representation): the plan is a fixed point of NL-MPC too.

    The plan is Euler-consistent in the rear-axle representation (the planner's eq. 3), so
    NL-MPC's front-axle prediction is the rear Euler step written in front coordinates
    (``nl_mpc._Defects``); an Euler step of ``f_front`` would miss the plan by ~1e-3 m per
    step and correct a perfectly tracked plan by ~1e-2 rad/s.
    """
    s, plan = scenario_plan
    tracker = make_tracker("nl", MpcSettings(prediction_model="none", weights="paper"), s.vehicle, plan.Ts)
    worst = []
    for half, k in ZERO_ERROR_KNOTS:
        h = plan.halves[half]
        if h.u[k, 0] <= 0:
            continue
        u, rec = _step(tracker, plan, _t(plan, half, k), h.x[k], u_last=h.u[k - 1])
        assert rec.front
        assert rec.success
        worst.append((float(np.abs(u - h.u[k]).max()), half, k))
    assert len(worst) >= 3
    err, half, k = max(worst)
    assert err < 1e-4, (
        f"NL-MPC at zero error deviates from u*(k) by {err:.2e} (half {half}, knot {k}) in the "
        "front-axle representation: its front-Euler prediction model is not consistent "
        "with the rear-Euler plan (see docstring)"
    )


# ---------------------------------------------------------------------------
# Representation switch and error frame
# ---------------------------------------------------------------------------


def _window(v, direction=None, x0=(0.0, 0.0, 0.0, 0.0)):
    v = np.asarray(v, float)
    N = len(v)
    x = np.tile(np.asarray(x0, float), (N + 1, 1))
    u = np.stack([v, np.zeros(N)], axis=1)
    d = np.asarray(direction if direction is not None else np.where(v < 0, -1, 1), int)
    return NominalWindow(half=0, knot=0, x=x, u=u, direction=d)


def test_use_front_follows_mean_planned_speed():
    st = MpcSettings()
    assert use_front(_window([0.5] * 10), st)
    assert not use_front(_window([-0.5] * 10), st)
    # a window across a cusp: the side with more motion decides
    assert use_front(_window([-0.2] * 3 + [1.0] * 7, direction=[-1] * 3 + [1] * 7), st)
    assert not use_front(_window([-1.0] * 7 + [0.2] * 3, direction=[-1] * 7 + [1] * 3), st)
    # at rest: the direction of the next moving knot
    assert use_front(_window([0.0] * 10, direction=[1] * 10), st)
    assert not use_front(_window([0.0] * 10, direction=[-1] * 10), st)
    # fixed representations ignore the plan
    assert use_front(_window([-0.5] * 10), MpcSettings(representation="front"))
    assert not use_front(_window([0.5] * 10), MpcSettings(representation="rear"))


def test_use_front_on_the_plan(scenario_plan):
    s, plan = scenario_plan
    st = MpcSettings()
    # both halves reverse first, then drive forward
    for half in (0, 1):
        assert not use_front(nominal_window(plan, _t(plan, half, 5), st.horizon), st)
        assert use_front(nominal_window(plan, _t(plan, half, 85), st.horizon), st)
    # past the end of the cycle the window is at rest: the direction fallback decides
    w = nominal_window(plan, 2 * plan.half_duration + 1.0, st.horizon)
    assert np.all(w.u == 0.0)
    assert use_front(w, st) == bool(w.direction[0] > 0)
    # near the end of a half the window is mostly at rest but still moving forward
    w = nominal_window(plan, _t(plan, 0, plan.N - 1), st.horizon)
    assert np.count_nonzero(w.u[:, 0]) == 1 and w.u[0, 0] > 0
    assert use_front(w, st)


def test_error_frame_front_position_and_wrapped_heading():
    p = VehicleParams()
    st = MpcSettings(prediction_model="none")
    x_nom0 = np.array([2.0, -1.0, 0.3, 0.2])
    w = _window([1.0] * 10, x0=x_nom0)
    x_meas = x_nom0 + np.array([0.1, -0.2, 0.05, 0.02])
    fr = error_frame(w, x_meas, st, p)
    assert fr.front
    np.testing.assert_allclose(fr.x_e0, rear_to_front(x_meas, p) - rear_to_front(x_nom0, p), atol=1e-12)
    # the position rows are the front-axle position error (not the rear one)
    assert np.abs(fr.x_e0[:2] - (x_meas - x_nom0)[:2]).max() > 1e-2
    np.testing.assert_allclose(fr.x_meas, rear_to_front(x_meas, p), atol=1e-12)
    assert fr.x_nom.shape == (11, 4)
    np.testing.assert_array_equal(fr.u_nom, w.u)
    # rear representation when reversing
    fr_r = error_frame(_window([-1.0] * 10, x0=x_nom0), x_meas, st, p)
    assert not fr_r.front
    np.testing.assert_allclose(fr_r.x_e0, x_meas - x_nom0, atol=1e-12)


@pytest.mark.parametrize("theta_nom", [0.3, 3.0, -3.1])
@pytest.mark.parametrize("v", [1.0, -1.0])
def test_error_frame_wraps_heading(theta_nom, v):
    p = VehicleParams()
    x_nom0 = np.array([2.0, -1.0, theta_nom, 0.1])
    w = _window([v] * 10, x0=x_nom0)
    x_meas = x_nom0.copy()
    x_meas[2] += 2 * np.pi + 0.1
    fr = error_frame(w, x_meas, MpcSettings(prediction_model="none"), p)
    assert fr.x_e0[2] == pytest.approx(0.1, abs=1e-12)
    # the whole nominal is shifted by the same whole turn
    np.testing.assert_allclose(np.diff(fr.x_nom[:, 2]), 0.0, atol=1e-12)
    assert fr.x_e0[3] == pytest.approx(0.0, abs=1e-12)
    # positions: the same as a measurement with theta_nom + 0.1
    x_alt = x_nom0.copy()
    x_alt[2] += 0.1
    fr_alt = error_frame(w, x_alt, MpcSettings(prediction_model="none"), p)
    np.testing.assert_allclose(fr.x_e0, fr_alt.x_e0, atol=1e-9)


# ---------------------------------------------------------------------------
# Rate bound
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("controller", ["lpv", "lti", "nl"])
def test_rate_bound_physical_vs_paper(controller, scenario_plan):
    s, plan = scenario_plan
    p = s.vehicle
    step = p.input_rate_max * plan.Ts
    half, k = 0, 60
    h = plan.halves[half]
    x_meas = h.x[k] + np.array([0.0, 1.5, 0.3, -0.1])  # large initial error
    u_last = h.u[k - 1]
    phys = make_tracker(controller, MpcSettings(formulation="physical"), p, plan.Ts)
    u_p, rec = _step(phys, plan, _t(plan, half, k), x_meas, u_last)
    assert rec.success, rec.status
    assert np.all(np.abs(u_p - u_last) <= step + 1e-6), (u_p - u_last, step)
    assert np.all(np.abs(u_p) <= p.input_max + 1e-6)
    paper = make_tracker(controller, MpcSettings(formulation="paper"), p, plan.Ts)
    u_q, rec = _step(paper, plan, _t(plan, half, k), x_meas, u_last)
    assert rec.success, rec.status
    assert np.all(np.abs(u_q) <= p.input_max + 1e-6)
    assert np.any(np.abs(u_q - u_last) > 1.5 * step), (u_q - u_last, step)


# ---------------------------------------------------------------------------
# Fault handling
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", ["physical", "paper"])
def test_injected_failures_fall_back_within_bounds(formulation, scenario_plan):
    s, plan = scenario_plan
    p, Ts = s.vehicle, plan.Ts
    tracker = make_tracker(
        "lpv", MpcSettings(formulation=formulation), p, Ts, faults=FaultInjection(solver_failure_rate=1.0, seed=3)
    )
    t0 = _t(plan, 0, 40)
    x_meas = nominal_window(plan, t0, 1).x[0] + np.array([0.3, -0.2, 0.1, 0.05])
    ctx = _context(tracker, plan, t0, x_meas, u_last=(0.0, 0.0))
    sim = Simulator(tracker, ctx)
    sim.Initialize()
    steps = 20
    cmds, recs = [], []
    for j in range(1, steps + 1):
        sim.AdvanceTo(t0 + j * Ts - 1e-9)
        cmds.append(tracker.GetOutputPort("u_cmd").Eval(sim.get_context()).copy())
        recs.append(tracker.last_step(sim.get_context()))
    cmds = np.array(cmds)
    np.testing.assert_allclose([r.t for r in recs], t0 + Ts * np.arange(steps), atol=1e-9)
    # injected, so not counted as real failures
    assert all(r.injected and not r.success and r.status == "injected failure" for r in recs)
    assert np.all(np.isfinite(cmds))
    assert np.all(np.abs(cmds) <= p.input_max + 1e-12)
    if formulation == "physical":
        du = np.diff(np.vstack([[0.0, 0.0], cmds]), axis=0)
        assert np.all(np.abs(du) <= p.input_rate_max * Ts + 1e-12)
    np.testing.assert_allclose([r.u for r in recs], cmds, atol=0)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_non_finite_measurement_gives_finite_command(controller, scenario_plan):
    s, plan = scenario_plan
    p = s.vehicle
    tracker = make_tracker(controller, MpcSettings(), p, plan.Ts)
    h = plan.halves[0]
    k = 50
    for bad in (np.array([np.nan, 0.0, 0.0, 0.0]), np.array([0.0, np.inf, 0.0, 0.0])):
        x_meas = h.x[k] + bad
        u, r = _step(tracker, plan, _t(plan, 0, k), x_meas, u_last=h.u[k - 1])
        assert np.all(np.isfinite(u))
        assert np.all(np.abs(u) <= p.input_max + 1e-12)
        assert np.all(np.abs(u - h.u[k - 1]) <= p.input_rate_max * plan.Ts + 1e-12)
        assert not r.success and not r.injected
        assert r.status == "non-finite measurement"


# ---------------------------------------------------------------------------
# The prediction model of the actuators (MpcSettings.prediction_model)
# ---------------------------------------------------------------------------

ACTUATOR_MODELS = {
    "none": ActuatorModel.direct(),
    "lag": ActuatorModel.lag(0.5, 0.2),
    "identified": ActuatorModel.identified(shipped_model().loaded, 0.2),
}


@pytest.mark.parametrize("name", list(ACTUATOR_MODELS))
def test_error_dynamics_in_place_is_the_augmented_euler_step(name):
    """The reused buffers equal augment(I + Ts df/dx, Ts df/du) of the model's own Jacobians,
    call after call (a stale entry of an earlier call would show)."""
    from wl_drake.model import jacobians_front, jacobians_rear

    model = ACTUATOR_MODELS[name]
    rng = np.random.default_rng(4)
    p = VehicleParams()
    buffers = {}
    for call in range(6):
        jac = (jacobians_front, jacobians_rear)[call % 2]
        dyn = buffers.setdefault(jac, ErrorDynamics(7, 0.2, model))
        x = rng.normal(size=(7, 4)) * [5.0, 5.0, 2.0, 0.3]
        u = rng.normal(size=(7, 2)) * [1.5, 0.2]
        J, Ju = jac(x, u, p)
        assert np.all(J[:, np.arange(4), np.arange(4)] == 0.0)  # what the buffer relies on
        A0, B0 = np.eye(4) + 0.2 * J, 0.2 * Ju
        if model.m:
            A0, B0 = augment(A0, B0, model)
        A, B = dyn(jac, x, u, p)
        np.testing.assert_allclose(A, A0, rtol=0, atol=1e-15, err_msg=f"call {call}")
        np.testing.assert_allclose(B, B0, rtol=0, atol=1e-15, err_msg=f"call {call}")


@pytest.mark.parametrize("name", ["lag", "identified"])
def test_augment_drives_the_kinematics_by_the_actuator_output(name):
    """[x; z]+ = [[A, B C], [0, A_z]] [x; z] + [[B D], [B_z]] u: the kinematic rows see the model's
    output w = C z + D u (the lagged speed, the servo's rate), not the command."""
    model = ACTUATOR_MODELS[name]
    Az, Bz, C, D = model.matrices
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(3, 4, 4)), rng.normal(size=(3, 4, 2))
    Aa, Ba = augment(A, B, model)
    z, u = rng.normal(size=4 + model.m), rng.normal(size=2)
    nxt = Aa[1] @ z + Ba[1] @ u
    np.testing.assert_allclose(nxt[:4], A[1] @ z[:4] + B[1] @ (C @ z[4:] + D @ u), atol=1e-12)
    np.testing.assert_allclose(nxt[4:], Az @ z[4:] + Bz @ u, atol=1e-12)
    if name == "lag":
        assert nxt[4] == pytest.approx(Az[0, 0] * z[4] + (1.0 - Az[0, 0]) * u[0])


@pytest.mark.parametrize(
    "controller,kw,tol",
    [("lpv", {}, 1e-6), ("lti", {"lti": LtiSettings(linearization="nominal")}, 1e-6), ("nl", {}, 1e-4)],
)
def test_zero_error_with_speed_lag_gives_the_nominal_command(controller, kw, tol, scenario_plan):
    """Measured pose and speed on the plan: the command is v_ref* = v* + (v*(k+1) - v*(k)) / alpha.

    Formulation 'paper': v_ref* may change by more than a_max Ts between knots (its jerk term),
    and an active rate bound would (correctly) move the command off the nominal.
    """
    s, plan = scenario_plan
    st = MpcSettings(**kw, prediction_model="lag", lag_time_constant_s=0.5, formulation="paper", weights="paper")
    alpha = 1.0 - np.exp(-plan.Ts / 0.5)
    tracker = make_tracker(controller, st, s.vehicle, plan.Ts)
    for half, k in ZERO_ERROR_KNOTS[:5]:
        h = plan.halves[half]
        u_last = np.array([h.u[k - 1, 0] + (h.u[k, 0] - h.u[k - 1, 0]) / alpha, h.u[k - 1, 1]])
        u = _update(tracker, plan, _t(plan, half, k), h.x[k], u_last=u_last, speed=h.u[k, 0])
        expected = [h.u[k, 0] + (h.u[k + 1, 0] - h.u[k, 0]) / alpha, h.u[k, 1]]
        np.testing.assert_allclose(u, expected, rtol=0, atol=tol, err_msg=f"half {half} knot {k}")


@pytest.mark.parametrize("formulation", ["physical", "paper"])
def test_row_presolve_leaves_the_optimum_unchanged(formulation, scenario_plan):
    """Rows dropped because the hard bounds make them redundant are never active.

    Articulation rows: the input (and rate) bounds keep gamma off its limit. Input-box rows
    (rate-limited formulation): the rate bounds keep u(i) inside the box.
    """
    from wl_drake.control import LpvMpc

    s, plan = scenario_plan
    st = MpcSettings(formulation=formulation)
    exact, presolved = LpvMpc(st, s.vehicle, plan.Ts), LpvMpc(st, s.vehicle, plan.Ts)
    exact.qp.presolve = False
    rng = np.random.default_rng(11)
    dropped_gamma = dropped_box = 0
    for half in (0, 1):
        for k in range(1, plan.N, 7):
            h = plan.halves[half]
            x = h.x[k] + rng.normal(scale=[0.2, 0.2, 0.05, 0.05])
            w = nominal_window(plan, _t(plan, half, k), st.horizon)
            a = exact.step(w, x, h.u[k - 1], h.u[k, 0])
            b = presolved.step(w, x, h.u[k - 1], h.u[k, 0])
            assert a.success and b.success
            # The applied (first) input is equal to the interior-point solver's accuracy. The tail
            # of the speed sequence is weakly determined (late speed commands move mostly the
            # unweighted speed state of the lag model, at a cost of R'R = 0.01 each), so the two
            # equivalent QPs' solutions land up to ~5e-3 apart there.
            np.testing.assert_allclose(b.u_seq[0], a.u_seq[0], atol=1e-4, err_msg=f"half {half} knot {k}")
            np.testing.assert_allclose(b.u_seq, a.u_seq, atol=2e-2, err_msg=f"half {half} knot {k}")
            assert exact.qp.active is exact.qp.soft
            P = presolved.qp.active
            upper = P.rows.evaluator().upper_bound()
            if P.gamma_up is None:
                dropped_gamma += st.horizon
            else:
                dropped_gamma += int(np.count_nonzero(np.isinf(upper[P.gamma_up])))
            dropped_box += int(np.count_nonzero(np.isinf(upper[P.box])))
    assert dropped_gamma > 0  # the presolve did drop rows on this plan
    if formulation == "physical":
        assert dropped_box > 0
    else:
        assert dropped_box == 0  # without rate rows nothing makes the box redundant


def test_short_horizon_solves_the_program_without_slacks(scenario_plan):
    """At N = 3 gamma cannot reach its limit from mid-range: the slack-free program is solved."""
    from wl_drake.control import LpvMpc

    s, plan = scenario_plan
    st = MpcSettings(horizon=3)
    exact, presolved = LpvMpc(st, s.vehicle, plan.Ts), LpvMpc(st, s.vehicle, plan.Ts)
    exact.qp.presolve = False
    h = plan.halves[0]
    ks = [k for k in range(1, plan.N - 5) if abs(h.x[k, 3]) < 0.1]
    assert ks
    for k in ks[:5]:
        w = nominal_window(plan, _t(plan, 0, k), 3)
        x = h.x[k] + np.array([0.05, -0.05, 0.02, 0.01])
        a, b = exact.step(w, x, h.u[k - 1], h.u[k, 0]), presolved.step(w, x, h.u[k - 1], h.u[k, 0])
        assert presolved.qp.active is presolved.qp.plain
        assert a.success and b.success
        np.testing.assert_allclose(b.u_seq, a.u_seq, atol=1e-5, err_msg=f"knot {k}")


def test_osqp_solves_the_same_qp_as_clarabel(scenario_plan):
    """The QP solver is a setting: OSQP (Drake's build, its own option names) gives the
    same applied input as Clarabel, to OSQP's tolerance."""
    from wl_drake.control import LpvMpc

    s, plan = scenario_plan
    cores = [
        LpvMpc(MpcSettings(qp=QpSettings(solver=name, osqp_eps=1e-6)), s.vehicle, plan.Ts)
        for name in ("clarabel", "osqp")
    ]
    h = plan.halves[1]
    for k in (10, 40, 70):
        w = nominal_window(plan, _t(plan, 1, k), 10)
        x = h.x[k] + np.array([0.1, -0.1, 0.02, 0.01])
        a, b = (c.step(w, x, h.u[k - 1], h.u[k, 0]) for c in cores)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(b.u_seq[0], a.u_seq[0], atol=1e-3, err_msg=f"knot {k}")


@pytest.mark.parametrize("N,n", [(1, 4), (10, 5), (40, 5)])
def test_condensed_prediction_equals_the_rollout(N, n):
    """E [1; U] = [x_e(0); ...; x_e(N)] of x_e(i+1) = A_i x_e(i) + B_i u_e(i), also when the
    condenser's buffers are reused for a second horizon."""
    from wl_drake.control import Condenser

    rng = np.random.default_rng(N)
    condenser = Condenser(N, n)
    for _ in range(2):
        A, B = np.eye(n) + 0.2 * rng.normal(size=(N, n, n)), rng.normal(size=(N, n, 2))
        x0, U = rng.normal(size=n), rng.normal(size=2 * N)
        xs = [x0]
        for i in range(N):
            xs.append(A[i] @ xs[-1] + B[i] @ U[2 * i : 2 * i + 2])
        E = condenser(A, B, x0)
        np.testing.assert_allclose(E @ np.concatenate([[1.0], U]), np.array(xs), rtol=1e-12, atol=1e-12)
