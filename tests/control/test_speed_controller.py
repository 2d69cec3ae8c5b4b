"""SpeedController on the longitudinal point mass: step response, reversal, rest, ports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from wl_drake.control import SpeedController, SpeedControllerParams
from wl_drake.model import LongitudinalParams
from wl_drake.plants import LongitudinalPointMass

pytestmark = pytest.mark.unit

LOG_PERIOD = 0.005  # s; fine enough to resolve a 1 s settling time to 0.5 %


@dataclass
class SpeedResponse:
    t: np.ndarray
    """Sample times (s)."""
    speed: np.ndarray
    """Speed of the point mass (m/s)."""
    force: np.ndarray
    """traction_cmd (N)."""


def simulate_speed_loop(v_ref: float, v0: float, duration: float, params=None) -> SpeedResponse:
    """Closed loop ConstantVectorSource(v_ref) -> SpeedController -> LongitudinalPointMass -> back."""
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("v_ref", ConstantVectorSource([v_ref]))
    controller = builder.AddNamedSystem("speed_controller", SpeedController(params=params))
    mass = builder.AddNamedSystem("longitudinal", LongitudinalPointMass(initial_speed=v0))
    builder.Connect(source.get_output_port(), controller.GetInputPort("v_ref"))
    builder.Connect(mass.GetOutputPort("speed"), controller.GetInputPort("speed"))
    builder.Connect(controller.GetOutputPort("traction_cmd"), mass.GetInputPort("traction_cmd"))
    speed_log = LogVectorOutput(mass.GetOutputPort("speed"), builder, publish_period=LOG_PERIOD)
    force_log = LogVectorOutput(controller.GetOutputPort("traction_cmd"), builder, publish_period=LOG_PERIOD)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    speed = speed_log.FindLog(context)
    return SpeedResponse(t=speed.sample_times(), speed=speed.data()[0], force=force_log.FindLog(context).data()[0])


def settling_time(r: SpeedResponse, v0: float, v_ref: float, band: float = 0.05) -> float:
    """First time after which the speed stays within ``band`` of the step size around
    ``v_ref`` (s); infinite if it is outside at the end of the log."""
    outside = np.flatnonzero(np.abs(r.speed - v_ref) > band * abs(v_ref - v0))
    if outside.size == 0:
        return 0.0
    return float(r.t[outside[-1] + 1]) if outside[-1] + 1 < r.t.size else np.inf


def overshoot(r: SpeedResponse, v0: float, v_ref: float) -> float:
    """Largest excursion beyond ``v_ref`` in the step's direction, relative to the step."""
    return max(0.0, float(np.max((r.speed - v_ref) / (v_ref - v0))))


def test_ports_are_named():
    controller = SpeedController()
    names = [controller.get_input_port(i).get_name() for i in range(controller.num_input_ports())]
    assert names == ["v_ref", "speed", "hold"]
    assert [controller.get_output_port(i).get_name() for i in range(controller.num_output_ports())] == ["traction_cmd"]
    assert controller.num_continuous_states() == 1  # the integrator


def test_step_response_settles_fast_with_small_overshoot():
    params = SpeedControllerParams()
    r = simulate_speed_loop(v_ref=1.0, v0=0.0, duration=6.0)
    # Brief: 5 % settling in about 1-2 s; linear theory with the defaults gives ~1.2 s.
    assert settling_time(r, 0.0, 1.0) < 3.0
    assert overshoot(r, 0.0, 1.0) < 0.10
    assert np.all(np.abs(r.force) <= params.force_max + 1e-6)


def test_step_response_matches_linear_theory():
    """With the feed-forward cancelling the rolling resistance the loop is
    V/V_ref = (K_p s + K_i) / (s^2 + K_p s + K_i); the nonlinear loop differs only while
    |v| < a few v_s, where tanh(v/v_s) != tanh(v_ref/v_s)."""
    p = SpeedControllerParams()
    v_ref = 2.0  # large against v_s = 0.05 m/s so the low-speed mismatch is brief
    r = simulate_speed_loop(v_ref=v_ref, v0=0.0, duration=5.0)
    p1, p2 = np.roots([1.0, p.kp, p.ki])  # distinct for the defaults (kp^2 > 4 ki)
    # Step response y(t) = v_ref (1 + r1 e^{p1 t} + r2 e^{p2 t}), r_i the residues of
    # (K_p s + K_i) / (s (s - p1) (s - p2)) at the poles.
    r1 = (p.kp * p1 + p.ki) / (p1 * (p1 - p2))
    r2 = (p.kp * p2 + p.ki) / (p2 * (p2 - p1))
    linear = v_ref * (1.0 + np.real(r1 * np.exp(p1 * r.t) + r2 * np.exp(p2 * r.t)))
    # The extra push of the feed-forward at low speed is at most c_rr g = 0.39 m/s^2 for
    # ~0.05 s, i.e. ~0.02 m/s, and decays with the loop; 0.05 m/s (2.5 %) bounds it.
    assert np.max(np.abs(r.speed - linear)) < 0.05


def test_reversal_has_no_windup_overshoot():
    params = SpeedControllerParams()
    r = simulate_speed_loop(v_ref=-2.5, v0=2.5, duration=6.0)
    # The force saturates at the start of the reversal (K_p * 5 m/s * m > F_max) ...
    assert np.max(np.abs(r.force)) == pytest.approx(params.force_max)
    assert np.all(np.abs(r.force) <= params.force_max + 1e-6)
    # ... yet the speed overshoots -2.5 m/s by < 10 % of the step and of |v_ref|, and
    # settles as fast as an unsaturated step.
    assert overshoot(r, 2.5, -2.5) < 0.10
    assert np.min(r.speed) > -2.5 - 0.10 * 2.5
    assert settling_time(r, 2.5, -2.5) < 3.0


LONG_SATURATION_FORCE = 40e3
"""N; with F_max = 40 kN (2 m/s^2 on 20 t) the reversal saturates for ~2.5 s, long
enough that an unprotected integrator winds up (the default F_max saturates only for the
first ~0.1 s, where windup hardly shows)."""


def test_anti_windup_matters_under_long_saturation():
    protected = simulate_speed_loop(
        v_ref=-2.5, v0=2.5, duration=8.0, params=SpeedControllerParams(force_max=LONG_SATURATION_FORCE)
    )
    # A fade-out band far beyond any force disables the conditional integration.
    unprotected = simulate_speed_loop(
        v_ref=-2.5,
        v0=2.5,
        duration=8.0,
        params=SpeedControllerParams(force_max=LONG_SATURATION_FORCE, windup_band=1e12),
    )
    # Measured: ~0.7 % with anti-windup, ~10 % without (and not settled after 8 s).
    assert overshoot(protected, 2.5, -2.5) < 0.03
    assert settling_time(protected, 2.5, -2.5) < 4.0
    assert overshoot(unprotected, 2.5, -2.5) > 3 * overshoot(protected, 2.5, -2.5) + 0.03


def test_zero_reference_at_rest_gives_zero_force():
    r = simulate_speed_loop(v_ref=0.0, v0=0.0, duration=2.0)
    # Exactly zero: tanh(0) = 0 and the integrator starts and stays at 0.
    assert np.all(r.force == 0.0)
    assert np.all(r.speed == 0.0)


# (case id, bad field values, expected message regex): validate() names the first bad field.
BAD_PARAMS = [
    pytest.param({"force_max": -1.0}, r"^force_max: must be > 0", id="force_max-negative"),
    pytest.param({"kp": 0.0}, r"^kp: must be > 0, got 0\.0$", id="kp-zero"),
    pytest.param({"ki": -0.2}, r"^ki: must be > 0, got -0\.2$", id="ki-negative"),
    pytest.param({"windup_band": 1e-9}, r"^windup_band: must be >= 1e-06, got 1e-09$", id="windup_band-subnormal"),
    pytest.param({"kp": float("nan")}, r"^kp: must be a finite number, got nan$", id="kp-nan"),
    # The inherited feed-forward model is checked too (LongitudinalParams.validate).
    pytest.param({"mass": 0.0}, r"^mass: must be > 0, got 0\.0$", id="feed-forward-mass-zero"),
    pytest.param(
        {"rolling_resistance": -0.04},
        r"^rolling_resistance: must be >= 0, got -0\.04$",
        id="feed-forward-rolling-resistance-negative",
    ),
]


@pytest.mark.parametrize("changes, message", BAD_PARAMS)
def test_params_validation_names_the_field(changes, message):
    with pytest.raises(ValueError, match=message):
        SpeedControllerParams(**changes).validate()


def test_feed_forward_model_is_the_plant_model():
    # One point-mass type for the feed-forward and the kinematic plant's truth, with the same
    # defaults: by default the feed-forward cancels the plant's rolling resistance exactly.
    controller, plant = SpeedControllerParams(), LongitudinalParams()
    assert isinstance(controller, LongitudinalParams)
    for name in ("mass", "rolling_resistance", "gravity", "smoothing_speed"):
        assert getattr(controller, name) == getattr(plant, name), name
    v = np.linspace(-3.0, 3.0, 13)
    np.testing.assert_array_equal(controller.feed_forward(v), plant.rolling_resistance_force(v))


def _forces_and_rates(v: float, hold: float | None, v_ref: float = 0.0, z: float = 0.0):
    """The controller's force and integrator rate at measured speed ``v``, ``hold`` on its port (None:
    unconnected), its integral z."""
    c = SpeedController()
    ctx = c.CreateDefaultContext()
    c.GetInputPort("v_ref").FixValue(ctx, [v_ref])
    c.GetInputPort("speed").FixValue(ctx, [v])
    if hold is not None:
        c.GetInputPort("hold").FixValue(ctx, [hold])
    c.set_integral(ctx, z)
    force = c.GetOutputPort("traction_cmd").Eval(ctx)[0]
    return float(force), float(c.EvalTimeDerivatives(ctx).get_vector().GetAtIndex(0)), c.params


@pytest.mark.parametrize("v", [0.05, -0.02, 0.0])
def test_a_held_stop_below_the_hold_speed_is_held_by_the_brake(v):
    """The supervisor's held stop, slower than ``hold_speed``: F = -m K_hold v, the integral frozen (a
    stopped machine on sloped ground does not creep); the same speed without the hold is the PI law."""
    force, zdot, p = _forces_and_rates(v, 1.0, z=0.3)
    assert force == pytest.approx(-p.mass * p.hold_gain * v) and zdot == 0.0
    free, free_zdot, _ = _forces_and_rates(v, 0.0, z=0.3)
    assert free == pytest.approx(p.mass * (p.kp * -v + p.ki * 0.3)) and free_zdot == pytest.approx(-v)
    assert (free, free_zdot) == _forces_and_rates(v, None, z=0.3)[:2]  # unconnected: no hold


def test_a_held_stop_above_the_hold_speed_is_the_speed_loops():
    """Above ``hold_speed`` the machine decays as the supervisor's stopping model predicts it: the PI law."""
    v = 0.5
    held = _forces_and_rates(v, 1.0)
    free = _forces_and_rates(v, 0.0)
    assert held[:2] == free[:2]


def test_the_hold_gain_is_bounded_as_the_speed_loop():
    with pytest.raises(ValueError, match=r"^hold_gain: must be <= 200 1/s"):
        SpeedControllerParams(hold_gain=1e4).validate()
