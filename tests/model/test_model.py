"""Invariants of the kinematic model (paper eq. 1-3) and its analytic Jacobians."""

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.symbolic import Evaluate, Expression, Jacobian, Variable

from wl_drake.model import VehicleParams
from wl_drake.model import kinematics as model

pytestmark = pytest.mark.unit

RNG = np.random.default_rng(7)
# Random states within the vehicle's range and inputs within (and a bit beyond) its limits.
STATES = np.column_stack(
    [RNG.uniform(-20, 20, 50), RNG.uniform(-20, 20, 50), RNG.uniform(-np.pi, np.pi, 50), RNG.uniform(-0.6, 0.6, 50)]
)
INPUTS = np.column_stack([RNG.uniform(-3, 3, 50), RNG.uniform(-0.4, 0.4, 50)])
GEOMETRIES = [VehicleParams(), VehicleParams(L_f=1.2, L_r=2.0)]


def _front_axle_velocity(x, u, p):
    """d/dt of the front-axle position, by the chain rule through the rear-axle dynamics."""
    xd = model.f_rear(x, u, p)
    th, ga = x[2], x[3]
    return np.array(
        [
            xd[0] - p.L_r * np.sin(th) * xd[2] - p.L_f * np.sin(th + ga) * (xd[2] + xd[3]),
            xd[1] + p.L_r * np.cos(th) * xd[2] + p.L_f * np.cos(th + ga) * (xd[2] + xd[3]),
        ]
    )


@pytest.mark.parametrize("p", GEOMETRIES)
def test_no_lateral_slip_at_either_axle(p):
    for x, u in zip(STATES, INPUTS):
        vr = model.f_rear(x, u, p)[:2]
        vf = _front_axle_velocity(x, u, p)
        # Cross product with the heading vanishes: the velocity is parallel to the body.
        assert abs(vr[0] * np.sin(x[2]) - vr[1] * np.cos(x[2])) < 1e-12
        a = x[2] + x[3]
        assert abs(vf[0] * np.sin(a) - vf[1] * np.cos(a)) < 1e-12
        # And its component along the front heading is the front speed of the module.
        assert np.dot(vf, [np.cos(a), np.sin(a)]) == pytest.approx(model.front_speed(x, u, p), abs=1e-12)


@pytest.mark.parametrize("p", GEOMETRIES)
def test_front_representation_round_trip_and_dynamics(p):
    for x, u in zip(STATES, INPUTS):
        xf = model.rear_to_front(x, p)
        np.testing.assert_allclose(model.front_to_rear(xf, p), x, atol=1e-12)
        np.testing.assert_allclose(model.rear_to_front_point(x, p), xf, rtol=0, atol=1e-14)
        # f_front is the time derivative of rear_to_front along f_rear.
        ff = model.f_front(xf, u, p)
        np.testing.assert_allclose(ff[:2], _front_axle_velocity(x, u, p), atol=1e-12)
        np.testing.assert_allclose(ff[2:], model.f_rear(x, u, p)[2:], atol=1e-15)


@pytest.mark.parametrize("p", GEOMETRIES)
@pytest.mark.parametrize("front", [False, True])
def test_jacobians_match_autodiff(p, front):
    f = model.f_front if front else model.f_rear
    jac = model.jacobians_front if front else model.jacobians_rear
    A, B = jac(STATES, INPUTS, p)
    for k, (x, u) in enumerate(zip(STATES, INPUTS)):
        xu = InitializeAutoDiff(np.concatenate([x, u])).ravel()
        J = ExtractGradient(f(xu[:4], xu[4:], p))
        np.testing.assert_allclose(np.hstack([A[k], B[k]]), J, atol=1e-9, rtol=0)


# numpy's object-dtype path probes float conversion of symbolic entries before calling
# Expression.sin/cos and warns; the results are exact symbolic expressions all the same.
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_jacobians_match_symbolic_differentiation():
    p = VehicleParams(L_f=1.3, L_r=1.9)
    xs = [Variable(n) for n in model.STATE_NAMES]
    us = [Variable(n) for n in model.INPUT_NAMES]
    fx = model.f_rear(np.array([Expression(v) for v in xs]), np.array([Expression(v) for v in us]), p)
    Jsym = Jacobian(fx, xs + us)
    for x, u in zip(STATES[:5], INPUTS[:5]):
        env = dict(zip(xs + us, np.concatenate([x, u])))
        A, B = model.jacobians_rear(x, u, p)
        np.testing.assert_allclose(np.hstack([A, B]), Evaluate(Jsym, env), atol=1e-9)


def test_euler_step_is_eq3():
    p = VehicleParams()
    x, u = STATES[0], INPUTS[0]
    np.testing.assert_allclose(model.euler_step(x, u, 0.2, p), x + 0.2 * model.f_rear(x, u, p))


def test_equal_lengths_agree_with_paper_eq1():
    """With L_f = L_r the paper's eq. (1) (front speed, its L placement) gives our heading rate."""
    p = VehicleParams()
    for x, u in zip(STATES, INPUTS):
        vf = model.front_speed(x, u, p)
        g, gd = x[3], u[1]
        paper = (vf * np.sin(g) - p.L_r * gd * np.cos(g)) / (p.L_f * np.cos(g) + p.L_r)
        assert model.f_rear(x, u, p)[2] == pytest.approx(paper, abs=1e-12)


def test_articulation_for_curvature_inverts_circle_radius():
    p = VehicleParams(L_f=1.4, L_r=1.8)
    for g in np.linspace(-0.5, 0.5, 11):
        if abs(g) < 1e-6:
            continue
        kappa = np.sign(g) / model.circle_radius(g, p)
        assert model.articulation_for_curvature(kappa, p) == pytest.approx(g, abs=1e-12)


def test_wrap_angle_range():
    a = model.wrap_angle(np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi + 1e-3, 0.1]))
    assert np.all(a > -np.pi) and np.all(a <= np.pi)
    assert a[0] == pytest.approx(np.pi) and a[4] == pytest.approx(0.1)


def test_batched_signed_distances_are_each_rectangles_and_their_gradient_is_the_difference_quotient():
    """``signed_distances_and_gradients`` (one pass over M rectangles, the planner's constraint) gives,
    per rectangle, the value of the independent ``signed_distance`` formula, and a gradient equal to
    central differences of it wherever the distance is smooth (away from the corner bisectors inside)."""
    from wl_drake.model import Rectangle, signed_distance, signed_distances_and_gradients

    rects = [
        Rectangle((6.3, 0.0), (4.0, 8.0), 0.0),
        Rectangle((3.7, 12.2), (9.0, 2.6), np.pi),
        Rectangle((1.0, -2.0), (1.5, 1.2), 0.85),
    ]
    rng = np.random.default_rng(7)
    points = rng.uniform(-6.0, 14.0, (40, 3, 2))
    sd, grad = signed_distances_and_gradients(points, rects)
    assert sd.shape == (40, 3, 3) and grad.shape == (40, 3, 3, 2)
    h = 1e-6
    for m, rect in enumerate(rects):
        np.testing.assert_allclose(sd[..., m], signed_distance(points, rect), rtol=0.0, atol=1e-12)
        fd = np.stack(
            [
                (signed_distance(points + h * e, rect) - signed_distance(points - h * e, rect)) / (2 * h)
                for e in np.eye(2)
            ],
            axis=-1,
        )
        smooth = np.linalg.norm(fd, axis=-1) > 0.999  # a kink inside gives |fd| < 1
        assert smooth.mean() > 0.9
        np.testing.assert_allclose(grad[..., m, :][smooth], fd[smooth], atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(grad[..., m, :], axis=-1), 1.0, atol=1e-12)  # a unit normal
