"""Kinematic plant of the closed loop: its structure, and its kinematics under a speed loop.

The contract it shares with the high-fidelity plant is tested in ``tests/plants/test_plant_interface.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from wl_drake.control import SpeedController
from wl_drake.model import LongitudinalParams, VehicleParams, circle_radius
from wl_drake.plants import (
    PLANT_INPUT_PORTS,
    PLANT_OUTPUT_PORTS,
    KinematicPlant,
    LongitudinalPointMass,
    make_kinematic_plant,
)

pytestmark = pytest.mark.unit

V_REF = 1.5  # m/s
GDOT = 0.05  # rad/s; reaches gamma = 0.2 rad (half of gamma_max) in 4 s
DURATION = 4.0  # s
LOG_PERIOD = 0.01  # s


def port_names(system, kind: str) -> list[str]:
    count = getattr(system, f"num_{kind}_ports")()
    return [getattr(system, f"get_{kind}_port")(i).get_name() for i in range(count)]


def test_structure_and_port_order():
    plant = make_kinematic_plant(VehicleParams())
    assert isinstance(plant, KinematicPlant)
    # Exactly the interface's ports, in its order: nothing extra to connect.
    assert port_names(plant, "input") == list(PLANT_INPUT_PORTS)
    assert port_names(plant, "output") == list(PLANT_OUTPUT_PORTS)
    for name in ("vehicle", "longitudinal", "u_mux"):
        assert plant.HasSubsystemNamed(name)


def test_point_mass_ports_and_rolling_resistance():
    mass = LongitudinalPointMass()
    assert port_names(mass, "input") == ["traction_cmd"]
    assert port_names(mass, "output") == ["speed"]
    p = LongitudinalParams()
    context = mass.CreateDefaultContext()
    mass.set_speed(context, 2.0)
    mass.GetInputPort("traction_cmd").FixValue(context, [0.0])
    # Coasting at 2 m/s = 40 v_s: tanh is 1 to 1e-34, so the deceleration is c_rr g.
    vdot = mass.EvalTimeDerivatives(context).CopyToVector()[0]
    assert vdot == pytest.approx(-p.rolling_resistance * p.gravity, rel=1e-12)
    # At rest with no force: no motion (tanh(0) = 0), the point of the regularisation.
    mass.set_speed(context, 0.0)
    assert mass.EvalTimeDerivatives(context).CopyToVector()[0] == 0.0


def simulate_closed_loop(x0, v0: float = 0.0, gdot_cmd: float = GDOT):
    """Speed controller on a constant v_ref and a constant articulation rate, on the plant."""
    vehicle = VehicleParams()
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", make_kinematic_plant(vehicle))
    controller = builder.AddNamedSystem("speed_controller", SpeedController())
    v_ref = builder.AddNamedSystem("v_ref", ConstantVectorSource([V_REF]))
    gdot = builder.AddNamedSystem("gdot", ConstantVectorSource([gdot_cmd]))
    builder.Connect(v_ref.get_output_port(), controller.GetInputPort("v_ref"))
    builder.Connect(plant.GetOutputPort("speed"), controller.GetInputPort("speed"))
    builder.Connect(controller.GetOutputPort("traction_cmd"), plant.GetInputPort("traction_cmd"))
    builder.Connect(gdot.get_output_port(), plant.GetInputPort("articulation_rate_cmd"))
    logs = {
        name: LogVectorOutput(plant.GetOutputPort(name), builder, publish_period=LOG_PERIOD)
        for name in ("state", "true_state", "speed", "true_speed", "front_state")
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    # Tight accuracy so that finite differences of the logged state test the
    # kinematics, not the integrator's error.
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    root_context = simulator.get_mutable_context()
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(root_context), x0, v0)
    simulator.AdvanceTo(DURATION)
    out = {name: log.FindLog(root_context) for name, log in logs.items()}
    t = out["state"].sample_times()
    return vehicle, t, {name: log.data().T for name, log in out.items()}


def test_closed_loop_follows_articulated_kinematics():
    x0 = np.array([1.0, -2.0, 0.3, 0.0])
    vehicle, t, data = simulate_closed_loop(x0)
    x, speed = data["state"], data["speed"][:, 0]
    np.testing.assert_array_equal(data["true_state"], x)
    np.testing.assert_array_equal(data["true_speed"][:, 0], speed)

    # The speed loop closes: within 5 % of v_ref after its ~1.2 s settling time.
    assert np.all(np.abs(speed[t > 2.0] - V_REF) < 0.05 * V_REF)

    # Differences over 10 ms against midpoint values: second-order accurate, so the
    # error is O(dt^2) = O(1e-4) times the signals' curvature; below 1e-5 for the smooth
    # heading and position here (measured ~1e-6). The speed itself has a large second derivative in the first ~0.1 s, where
    # the feed-forward's tanh(v_ref/v_s) meets the plant's tanh(v/v_s) (measured 2e-4).
    dt = np.diff(t)[:, None]
    mid = 0.5 * (x[1:] + x[:-1])
    rate = np.diff(x, axis=0) / dt
    v_mid = 0.5 * (speed[1:] + speed[:-1])
    # No lateral slip of the rear axle: its velocity is parallel to the heading theta.
    lateral = -rate[:, 0] * np.sin(mid[:, 2]) + rate[:, 1] * np.cos(mid[:, 2])
    longitudinal = rate[:, 0] * np.cos(mid[:, 2]) + rate[:, 1] * np.sin(mid[:, 2])
    assert np.max(np.abs(lateral)) < 1e-5
    # Its speed along the heading is the plant's `speed` output (the u[0] of the mux).
    np.testing.assert_allclose(longitudinal, v_mid, atol=1e-3)
    # The articulation follows the commanded rate exactly.
    np.testing.assert_allclose(x[:, 3], x0[3] + GDOT * t, atol=1e-6)
    # Heading rate of eq. (1) with the logged speed and articulation.
    gamma = mid[:, 3]
    thetadot = (v_mid * np.sin(gamma) - vehicle.L_f * GDOT) / (vehicle.L_r * np.cos(gamma) + vehicle.L_f)
    np.testing.assert_allclose(rate[:, 2], thetadot, atol=1e-5)

    # The front_state output is the front axle of the same body.
    theta, g = x[:, 2], x[:, 3]
    front = x[:, :2] + vehicle.L_r * np.c_[np.cos(theta), np.sin(theta)]
    front += vehicle.L_f * np.c_[np.cos(theta + g), np.sin(theta + g)]
    np.testing.assert_allclose(data["front_state"][:, :2], front, atol=1e-9)


def test_constant_articulation_drives_the_model_circle():
    """At gdot = 0 the rear axle drives the circle of :func:`wl_drake.model.circle_radius`,
    whatever the speed profile: its centre p_r + R n(theta) stays put."""
    gamma = 0.3  # rad, R = 10.6 m for L_f = L_r = 1.6 m
    vehicle, _, data = simulate_closed_loop(np.array([2.0, 1.0, 0.4, gamma]), gdot_cmd=0.0)
    x = data["state"]
    radius = circle_radius(gamma, vehicle)
    # gamma > 0 turns left (thetadot > 0 for v > 0): the centre is on the left normal.
    centre = x[:, :2] + radius * np.c_[-np.sin(x[:, 2]), np.cos(x[:, 2])]
    assert np.ptp(x[:, 2]) > 0.4  # drove a real arc (~5.5 m of a 10.6 m circle), not a point
    # 1e-6 m: integrator accuracy 1e-8 relative over a few metres of travel (measured 4e-11).
    np.testing.assert_allclose(centre, np.broadcast_to(centre[0], centre.shape), atol=1e-6)
    np.testing.assert_allclose(x[:, 3], gamma, atol=0.0)
