"""The clearance rows of LPV-/LTI-MPC (issue 13): the shared clearance function, the rows in the QP,
their presolve, and the closed loop."""

from dataclasses import replace

import numpy as np
import pytest

from wl_drake.analysis import run_cycle
from wl_drake.control import MpcSettings
from wl_drake.control.error_frame import ErrorDynamics
from wl_drake.control.linear_qp import LinearMpcQp
from wl_drake.model import ActuatorModel, Rectangle, VehicleParams, euler_step, jacobians_rear, rear_to_front
from wl_drake.optim import machine_clearances
from wl_drake.optim.clearance import axle_clearances
from wl_drake.sim import CycleSettings

pytestmark = pytest.mark.loop

TS = 0.2


def test_clearance_gradient_in_both_representations():
    """Front- and rear-axle states of one pose give the same distances; gradients match central
    differences (step 1e-6: truncation ~1e-12, round-off ~1e-10; 1e-7 leaves room)."""
    p = VehicleParams()
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(-5, 5, (6, 2)), rng.uniform(-3, 3, 6), rng.uniform(-0.6, 0.6, 6)])
    obstacles = [Rectangle((1.0, 2.0), (3.0, 1.0), 0.3), Rectangle((-2.0, -1.0), (2.0, 4.0), -0.7)]
    xf = rear_to_front(x.T, p).T
    sd_r, _ = axle_clearances(x, p, obstacles)
    np.testing.assert_allclose(axle_clearances(xf, p, obstacles, front=True)[0], sd_r, atol=1e-12)
    h = 1e-6
    for front, xs in ((False, x), (True, xf)):
        _, grad = axle_clearances(xs, p, obstacles, front=front)
        for c in range(4):
            dx = h * np.eye(4)[c]
            fd = (
                axle_clearances(xs + dx, p, obstacles, front=front)[0]
                - axle_clearances(xs - dx, p, obstacles, front=front)[0]
            ) / (2 * h)
            np.testing.assert_allclose(grad[..., c], fd, atol=1e-7)


def _straight_problem(N: int, settings: MpcSettings, obstacles):
    """A straight nominal along +x at 1 m/s (rear axle), its (A_i, B_i), and a QP with ``obstacles``."""
    p = VehicleParams()
    x_nom = np.zeros((N + 1, 4))
    x_nom[:, 0] = TS * np.arange(N + 1)
    u_nom = np.tile([1.0, 0.0], (N, 1))
    A, B = ErrorDynamics(N, TS, ActuatorModel.direct())(jacobians_rear, x_nom[:-1], u_nom, p)
    qp = LinearMpcQp(settings, p, TS, obstacles)
    return p, x_nom, u_nom, A.copy(), B.copy(), qp


def _linearised_clearance(p, x_nom, A, B, x_e0, u_e, obstacles):
    """sd(x*_i) + grad sd(x*_i) . x_e(i), i = 1..N, from an independent roll-out of the error dynamics."""
    x_e = [x_e0]
    for i in range(len(A)):
        x_e.append(A[i] @ x_e[-1] + B[i] @ u_e[i])
    sd, grad = axle_clearances(x_nom[1:], p, obstacles)
    return sd + np.einsum("ijmk,ik->ijm", grad, np.array(x_e[1:]))


def _true_clearance(p, x_nom, x_e0, u_nom, u_e, obstacles):
    """Clearance of the nonlinear Euler roll-out (eq. 3) of u* + u_e from x*_0 + x_e0."""
    x = [x_nom[0] + x_e0]
    for u in u_nom + u_e:
        x.append(euler_step(x[-1], u, TS, p))
    return axle_clearances(np.array(x[1:]), p, obstacles, gradient=False)[0]


def test_rows_move_the_solution_away_from_an_obstacle_beside_the_path():
    """A wall 1.0 m left of the straight nominal (the plan's clearance), the machine 0.7 m left of
    it (0.3 m from the wall): the unconstrained QP returns slowly and predicts clearances below the
    0.6 m margin; with the rows the prediction keeps the margin up to the slack (step 1 cannot be
    changed: y(1) depends on theta(0) only), its clearance is larger at every step, and the
    nonlinear roll-out of its inputs keeps a larger clearance too."""
    N = 10
    wall = [Rectangle((2.0, 2.0), (40.0, 2.0))]  # lower face at y = 1.0
    st = MpcSettings(horizon=N, prediction_model="none", obstacle_rows=True)
    p, x_nom, u_nom, A, B, qp = _straight_problem(N, st, wall)
    _, _, _, _, _, free = _straight_problem(N, replace(st, obstacle_rows=False), wall)
    x_e0 = np.array([0.0, 0.7, 0.0, 0.0])
    u_last = u_nom[0]
    args = (x_e0, A, B, u_nom, x_nom[:, 3], u_last)
    with_rows = qp.solve(*args, x_nom=x_nom)
    without = free.solve(*args, x_nom=x_nom)
    assert with_rows.success and without.success
    assert qp.active is qp.with_clearance  # the premise: rows kept
    d_free = _linearised_clearance(p, x_nom, A, B, x_e0, without.u_e, wall).min(axis=(1, 2))
    d_rows = _linearised_clearance(p, x_nom, A, B, x_e0, with_rows.u_e, wall).min(axis=(1, 2))
    margin = st.obstacle_margin
    assert d_free[2:].min() < margin - 0.1  # the premise: without rows the margin is lost
    # The rows hold up to their slack (1e-6: Clarabel's tolerance on the row residual).
    assert np.all(d_rows >= margin - with_rows.clearance_slack_max - 1e-6)
    assert np.all(d_rows >= d_free - 1e-9)
    assert d_rows[2:].min() > d_free[2:].min() + 0.1
    true_rows = _true_clearance(p, x_nom, x_e0, u_nom, with_rows.u_e, wall).min()
    true_free = _true_clearance(p, x_nom, x_e0, u_nom, without.u_e, wall).min()
    assert true_rows > true_free


@pytest.mark.parametrize("formulation", ["physical", "paper"])
def test_far_from_obstacles_the_solution_is_unchanged(formulation):
    """An obstacle 50 m away: the presolve drops every row, the program without obstacles is solved
    and the solution is bit-identical to that of the QP without obstacles."""
    N = 10
    far = [Rectangle((2.0, 50.0), (4.0, 4.0))]
    st = MpcSettings(horizon=N, prediction_model="none", formulation=formulation, obstacle_rows=True)
    _, x_nom, u_nom, A, B, qp = _straight_problem(N, st, far)
    _, _, _, _, _, plain = _straight_problem(N, st, [])
    x_e0 = np.array([0.1, 0.3, -0.05, 0.02])
    args = (x_e0, A, B, u_nom, x_nom[:, 3], u_nom[0])
    a, b = qp.solve(*args, x_nom=x_nom), plain.solve(*args, x_nom=x_nom)
    assert qp.active is not qp.with_clearance
    assert np.array_equal(a.u_e, b.u_e)


@pytest.mark.parametrize("model, wall_y, offset", [("points", 2.0, 0.7), ("outline", 3.0, 0.55)])
def test_clearance_presolve_is_exact(model, wall_y, offset):
    """Near the wall, the QP with the presolve and with every row gives the same solution
    (1e-6: Clarabel's tolerance; the presolve drops only rows that cannot be active); the far
    obstacle alone keeps no row (the plain QP is solved)."""
    N = 10
    wall = [Rectangle((2.0, wall_y), (40.0, 2.0)), Rectangle((2.0, -30.0), (4.0, 4.0))]
    st = MpcSettings(horizon=N, prediction_model="none", obstacle_rows=True, obstacle_rows_model=model)
    _, x_nom, u_nom, A, B, qp = _straight_problem(N, st, wall)
    _, _, _, _, _, full = _straight_problem(N, st, wall)
    full.presolve = False
    args = (np.array([0.0, offset, 0.0, 0.0]), A, B, u_nom, x_nom[:, 3], u_nom[0])
    a, b = qp.solve(*args, x_nom=x_nom), full.solve(*args, x_nom=x_nom)
    assert len(qp.active.clearance.evaluator().lower_bound()) < len(full.active.clearance.evaluator().lower_bound())
    np.testing.assert_allclose(a.u_e, b.u_e, atol=1e-6)
    _, _, _, _, _, far = _straight_problem(N, st, wall[1:])
    far.solve(*args, x_nom=x_nom)
    assert far.active is not far.with_clearance


@pytest.mark.parametrize("controller", ["lpv", "lti"])
def test_rows_raise_the_closed_loop_clearance(controller, paper_scenario, paper_plan):
    """Kinematic plant, the paper's site and its point-model plan (the rows keep the axle points), +1.0 m
    lateral offset. Measured (min clearance of the axle points):
    LPV 0.566 m without rows, 0.593 m with (about the 0.6 m margin); LTI -0.805 m without, -0.544 m
    with. Asserted: an improvement of at least 0.01 m (LPV's is 0.027 m). The supervisor is off: this
    is the trackers' own clearance (with it, LTI-MPC is stopped before it comes close)."""
    clearance = {rows: _offset_run(paper_scenario, paper_plan, controller, rows)["min_clearance_m"] for rows in (0, 1)}
    assert clearance[True] > clearance[False] + 0.01, clearance


def _offset_run(scenario, plan, controller: str, rows: bool, model: str = "points") -> dict:
    """The metrics of a kinematic run 1.0 m left of ``plan``, the supervisor off, with or without rows."""
    st = CycleSettings()
    st = replace(
        st,
        lateral_offset=1.0,
        mpc=replace(st.mpc, obstacle_rows=bool(rows), obstacle_rows_model=model),
        supervisor=replace(st.supervisor, enabled=False),
    )
    _, metrics = run_cycle(scenario, plan, controller=controller, plant="kinematic", settings=st, quiet=True)
    assert metrics["solver_failures"] == 0
    return metrics


# ---------------------------------------------------------------------------
# NL-MPC's clearance constraints (nonlinear form)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("front", [False, True])
def test_nl_clearance_constraint_gradient_matches_finite_differences(front):
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    from wl_drake.control.nl_clearance import ClearanceConstraint

    p = VehicleParams()
    obstacles = [Rectangle((5.0, 3.0), (3.0, 2.0)), Rectangle((-4.0, -3.0), (2.0, 2.0))]
    N = 4
    con = ClearanceConstraint(N, p, obstacles, front=front)
    rng = np.random.default_rng(5)
    x = np.column_stack(
        [rng.uniform(-2, 6, N), rng.uniform(-1, 1.5, N), rng.uniform(-1, 1, N), rng.uniform(-0.3, 0.3, N)]
    )
    z = np.concatenate([x.ravel(), rng.uniform(0, 0.2, N)])
    J = ExtractGradient(con(InitializeAutoDiff(z)))
    h = 1e-6
    J_fd = np.column_stack([(con(z + h * e) - con(z - h * e)) / (2 * h) for e in np.eye(len(z))])
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6)
    # the declared sparsity covers every nonzero
    declared = np.zeros_like(J, dtype=bool)
    for r, c in con.sparsity:
        declared[r, c] = True
    assert not np.any((np.abs(J) > 1e-12) & ~declared)


def test_nl_clearance_moves_the_solution_away_from_a_wall_and_is_inactive_far_from_one():
    """NL-MPC on the straight nominal, 0.7 m left of it with a wall 1.0 m left of the path: with the
    constraints its predicted clearance is larger; with the wall far away the solution is unchanged."""
    from wl_drake.control import NlMpc, NominalWindow

    N = 10
    p = VehicleParams()
    x_nom = np.zeros((N + 1, 4))
    x_nom[:, 0] = np.arange(N + 1) * TS * 1.0
    u_nom = np.tile([1.0, 0.0], (N, 1))
    window = NominalWindow(half=0, knot=5, x=x_nom, u=u_nom, direction=np.ones(N), u_end=np.array([1.0, 0.0]))
    x_meas = np.array([0.0, 0.7, 0.0, 0.0])
    results = {}
    for name, wall_y in (("near", 2.0), ("far", 30.0)):
        wall = [Rectangle((20.0, wall_y), (40.0, 2.0))]  # lower face at wall_y - 1
        for rows in (True, False):
            st = MpcSettings(horizon=N, prediction_model="none", obstacle_rows=rows, representation="rear")
            core = NlMpc(st, p, TS, obstacles=wall)
            out = core.step(window, x_meas, np.array([1.0, 0.0]), 1.0)
            assert out.success, out.status
            xs = [x_meas]
            for u in out.u_seq:
                xs.append(euler_step(xs[-1], u, TS, p))
            results[(name, rows)] = (out.u_seq, axle_clearances(np.array(xs[1:]), p, wall, gradient=False)[0].min())
    assert results[("near", True)][1] > results[("near", False)][1] + 0.02
    np.testing.assert_allclose(results[("far", True)][0], results[("far", False)][0], atol=1e-4)


# ---------------------------------------------------------------------------
# The rows by the machine's outline (mpc.obstacle_rows_model: outline)
# ---------------------------------------------------------------------------

OUTLINE = dict(obstacle_rows_model="outline")


def test_the_outline_rows_agree_in_both_representations_and_with_their_gradients():
    """The rows of one pose are the same from its front- and rear-axle states; their gradients match
    central differences in each; 'points' is the axle points' distances, reshaped."""
    p = VehicleParams()
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(-6, 6, (8, 2)), rng.uniform(-3, 3, 8), rng.uniform(-0.6, 0.6, 8)])
    obstacles = [
        Rectangle((1.0, 2.0), (3.0, 1.0), 0.3),
        Rectangle((-2.0, -1.0), (2.0, 4.0), -0.7, bucket_may_enter=True),
    ]
    xf = rear_to_front(x.T, p).T
    sd_r, _ = machine_clearances(x, p, obstacles, "outline")
    assert sd_r.shape == (8, 8 * 5)  # both frames from both obstacles, the bucket from the first only
    np.testing.assert_allclose(machine_clearances(xf, p, obstacles, "outline", front=True)[0], sd_r, atol=1e-12)
    h = 1e-6
    for front, xs in ((False, x), (True, xf)):
        _, grad = machine_clearances(xs, p, obstacles, "outline", front=front)
        for c in range(4):
            dx = h * np.eye(4)[c]
            fd = (
                machine_clearances(xs + dx, p, obstacles, "outline", front=front)[0]
                - machine_clearances(xs - dx, p, obstacles, "outline", front=front)[0]
            ) / (2 * h)
            np.testing.assert_allclose(grad[..., c], fd, atol=1e-6)
    points, _ = machine_clearances(x, p, obstacles, "points")
    np.testing.assert_array_equal(points, axle_clearances(x, p, obstacles)[0].reshape(8, -1))
    with pytest.raises(ValueError, match="model"):
        machine_clearances(x, p, obstacles, "frames")


def _outline_linearised(p, x_nom, A, B, x_e0, u_e, obstacles):
    x_e = [x_e0]
    for i in range(len(A)):
        x_e.append(A[i] @ x_e[-1] + B[i] @ u_e[i])
    sd, grad = machine_clearances(x_nom[1:], p, obstacles, "outline")
    return (sd + np.einsum("irk,ik->ir", grad, np.array(x_e[1:]))).min(axis=1)


def _outline_true(p, x_nom, x_e0, u_nom, u_e, obstacles):
    x = [x_nom[0] + x_e0]
    for u in u_nom + u_e:
        x.append(euler_step(x[-1], u, TS, p))
    return machine_clearances(np.array(x[1:]), p, obstacles, "outline", gradient=False)[0].min()


def test_outline_rows_move_the_solution_away_from_a_wall_beside_the_path():
    """A wall 0.6 m beside the straight nominal's bucket (its lower face at y = 2.0, the bucket's side
    at 1.4), the machine 0.55 m towards it (0.05 m left): unconstrained, the QP predicts the outline
    within the 0.3 m margin; with the rows it keeps it up to the slack from step 2 on, larger at every
    step, and the nonlinear roll-out of its inputs keeps the machine's outline farther too."""
    N = 10
    wall = [Rectangle((2.0, 3.0), (40.0, 2.0))]
    st = MpcSettings(horizon=N, prediction_model="none", obstacle_rows=True, **OUTLINE)
    p, x_nom, u_nom, A, B, qp = _straight_problem(N, st, wall)
    _, _, _, _, _, free = _straight_problem(N, replace(st, obstacle_rows=False), wall)
    x_e0 = np.array([0.0, 0.55, 0.0, 0.0])
    args = (x_e0, A, B, u_nom, x_nom[:, 3], u_nom[0])
    with_rows, without = qp.solve(*args, x_nom=x_nom), free.solve(*args, x_nom=x_nom)
    assert with_rows.success and without.success and qp.active is qp.with_clearance
    d_free = _outline_linearised(p, x_nom, A, B, x_e0, without.u_e, wall)
    d_rows = _outline_linearised(p, x_nom, A, B, x_e0, with_rows.u_e, wall)
    margin = st.rows_margin()
    assert margin == st.outline_obstacle_margin == 0.3
    assert d_free[2:].min() < margin - 0.1  # the premise
    assert np.all(d_rows[1:] >= margin - with_rows.clearance_slack_max - 1e-6)
    assert np.all(d_rows >= d_free - 1e-9) and d_rows[2:].min() > d_free[2:].min() + 0.1
    assert _outline_true(p, x_nom, x_e0, u_nom, with_rows.u_e, wall) > _outline_true(
        p, x_nom, x_e0, u_nom, without.u_e, wall
    )


def test_nl_outline_clearance_moves_the_solution_away_from_a_wall_and_its_gradient_is_exact():
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    from wl_drake.control import NlMpc, NominalWindow
    from wl_drake.control.nl_clearance import ClearanceConstraint

    p = VehicleParams()
    N = 10
    con = ClearanceConstraint(4, p, [Rectangle((5.0, 3.0), (3.0, 2.0))], front=True, model="outline")
    rng = np.random.default_rng(7)
    x = np.column_stack(
        [rng.uniform(-2, 6, 4), rng.uniform(-1, 1.5, 4), rng.uniform(-1, 1, 4), rng.uniform(-0.3, 0.3, 4)]
    )
    z = np.concatenate([x.ravel(), rng.uniform(0, 0.2, 4)])
    J = ExtractGradient(con(InitializeAutoDiff(z)))
    h = 1e-6
    J_fd = np.column_stack([(con(z + h * e) - con(z - h * e)) / (2 * h) for e in np.eye(len(z))])
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6)
    x_nom = np.zeros((N + 1, 4))
    x_nom[:, 0] = np.arange(N + 1) * TS
    u_nom = np.tile([1.0, 0.0], (N, 1))
    window = NominalWindow(half=0, knot=5, x=x_nom, u=u_nom, direction=np.ones(N), u_end=np.array([1.0, 0.0]))
    x_meas = np.array([0.0, 0.55, 0.0, 0.0])
    wall = [Rectangle((20.0, 3.0), (40.0, 2.0))]
    clear = {}
    for rows in (True, False):
        st = MpcSettings(horizon=N, prediction_model="none", obstacle_rows=rows, representation="rear", **OUTLINE)
        out = NlMpc(st, p, TS, obstacles=wall).step(window, x_meas, np.array([1.0, 0.0]), 1.0)
        assert out.success, out.status
        xs = [x_meas]
        for u in out.u_seq:
            xs.append(euler_step(xs[-1], u, TS, p))
        clear[rows] = machine_clearances(np.array(xs[1:]), p, wall, "outline", gradient=False)[0].min()
    assert clear[True] > clear[False] + 0.02, clear


@pytest.mark.parametrize("controller", ["lpv", "lti"])
def test_outline_rows_raise_the_closed_loop_frame_clearance(controller, default_scenario, default_plan):
    """Kinematic plant, the default site and its plan, +1.0 m lateral offset, the supervisor off (the
    trackers' own clearance). Measured (2026-12-24, the frames' least clearance): LPV-MPC 0.195 m
    without rows, 0.195 m with the axle points' rows, 0.253 m with the outline's; LTI-MPC -1.432,
    -1.239 and -1.062 m. Asserted: the outline's rows raise the frames' clearance by 0.03 m at least."""
    frames = {
        rows: _offset_run(default_scenario, default_plan, controller, rows, "outline")["min_frame_clearance_m"]
        for rows in (0, 1)
    }
    assert frames[True] > frames[False] + 0.03, frames
