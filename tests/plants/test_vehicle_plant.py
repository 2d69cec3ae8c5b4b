"""The kinematic ArticulatedVehicle under Drake's Simulator."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from wl_drake.model import VehicleParams, circle_radius, rear_to_front
from wl_drake.plants import ArticulatedVehicle

pytestmark = pytest.mark.unit


def _simulate(u, x0, t_final, p=VehicleParams()):  # noqa: B008 (frozen parameters, never mutated)
    b = DiagramBuilder()
    veh = b.AddSystem(ArticulatedVehicle(params=p, initial_state=x0))
    src = b.AddSystem(ConstantVectorSource(np.asarray(u, float)))
    b.Connect(src.get_output_port(), veh.GetInputPort("u"))
    log = b.AddSystem(VectorLogSink(4, 0.05))
    b.Connect(veh.GetOutputPort("state"), log.get_input_port())
    flog = b.AddSystem(VectorLogSink(4, 0.05))
    b.Connect(veh.GetOutputPort("front_state"), flog.get_input_port())
    d = b.Build()
    sim = Simulator(d)
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    sim.AdvanceTo(t_final)
    ctx = sim.get_context()
    return log.FindLog(ctx).sample_times(), log.FindLog(ctx).data().T, flog.FindLog(ctx).data().T


def test_ports():
    veh = ArticulatedVehicle()
    assert veh.num_continuous_states() == 4
    assert veh.GetInputPort("u").size() == 2
    assert veh.GetOutputPort("state").size() == 4
    assert veh.GetOutputPort("front_state").size() == 4


@pytest.mark.parametrize("gamma", [0.2, -0.35])
@pytest.mark.parametrize("v", [1.5, -1.0])
def test_constant_articulation_drives_the_closed_form_circle(gamma, v):
    p = VehicleParams()
    t, x, _ = _simulate([v, 0.0], [1.0, 2.0, 0.3, gamma], 30.0, p)
    R = circle_radius(gamma, p)
    # Centre of the rear-axle circle: R along the rear body's left normal, on the turning side.
    th0 = 0.3
    centre = np.array([1.0, 2.0]) + np.sign(gamma) * R * np.array([-np.sin(th0), np.cos(th0)])
    r = np.linalg.norm(x[:, :2] - centre, axis=1)
    np.testing.assert_allclose(r, R, atol=1e-5)  # integrator accuracy 1e-8 over 30 s
    np.testing.assert_allclose(x[:, 3], gamma, atol=1e-12)


def test_no_slip_invariant_along_simulated_trajectory():
    t, x, xf = _simulate([1.2, 0.05], [0.0, 0.0, 0.0, -0.2], 10.0)
    dt = np.diff(t)
    for pos, heading in ((x[:, :2], x[:, 2]), (xf[:, :2], xf[:, 2] + xf[:, 3])):
        vel = np.diff(pos, axis=0) / dt[:, None]
        mid = 0.5 * (heading[1:] + heading[:-1])
        lateral = vel[:, 0] * np.sin(mid) - vel[:, 1] * np.cos(mid)
        assert np.max(np.abs(lateral)) < 2e-3  # finite-difference error at 20 Hz, O(dt^2)
    np.testing.assert_allclose(xf, np.array([rear_to_front(xi, VehicleParams()) for xi in x]), atol=1e-12)


def test_zero_articulation_keeps_heading():
    t, x, _ = _simulate([2.0, 0.0], [0.0, 0.0, 0.7, 0.0], 5.0)
    np.testing.assert_allclose(x[:, 2], 0.7, atol=1e-12)
    np.testing.assert_allclose(x[-1, :2], 2.0 * 5.0 * np.array([np.cos(0.7), np.sin(0.7)]), atol=1e-6)
