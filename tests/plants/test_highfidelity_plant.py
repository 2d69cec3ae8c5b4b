"""Physics and contracts of the high-fidelity plant (``wl_drake.plants.highfidelity``)."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from wl_drake.model import VehicleParams
from wl_drake.plants import (
    GRAVITY,
    ArticulatedVehicle,
    HighFidelityParams,
    HighFidelityState,
    HighFidelityWheelLoader,
    effective_mass,
    make_highfidelity_plant,
    simulate_open_loop,
)
from wl_drake.site import validate_tree

pytestmark = pytest.mark.unit

VEHICLE = VehicleParams()
LOADED = 1e3  # payload_until_s far beyond every run: loaded throughout
EMPTY = -1e3  # payload dumped long before t = 0


def ideal(**changes) -> HighFidelityParams:
    """No slip, no disturbances, no noise (lags on unless changed)."""
    base = HighFidelityParams(slip=False, disturbances=False, measurement_noise=False)
    return dataclasses.replace(base, **changes)


def run(params, times, commands, duration, *, payload_until_s=EMPTY, seed=0, log_period=0.02, **kw):
    return simulate_open_loop(
        VEHICLE,
        params,
        times=times,
        commands=commands,
        duration=duration,
        payload_until_s=payload_until_s,
        seed=seed,
        log_period=log_period,
        **kw,
    )


def test_ports_are_named_with_the_documented_sizes():
    plant = make_highfidelity_plant(VEHICLE, payload_until_s=20.0)
    assert plant.get_name() == "plant"
    assert plant.GetInputPort("traction_cmd").size() == 1
    assert plant.GetInputPort("articulation_rate_cmd").size() == 1
    sizes = {
        "state": 4,
        "speed": 1,
        "front_state": 4,
        "true_state": 4,
        "true_speed": 1,
        "articulation_rate": 1,
        "traction_force": 1,
        "brake_force": 1,
        "axle_forces": 2,
        "slip_velocities": 2,
        "payload_mass": 1,
    }
    for name, size in sizes.items():
        assert plant.GetOutputPort(name).size() == size, name
    # With the lags on, no output depends on the inputs: trackers and speed controllers with
    # direct feedthrough can close the loop without an algebraic loop.
    for name in sizes:
        for port in ("traction_cmd", "articulation_rate_cmd"):
            assert not plant.HasDirectFeedthrough(
                plant.GetInputPort(port).get_index(), plant.GetOutputPort(name).get_index()
            ), (port, name)


def test_params_load_from_yaml():
    params = yaml_load_typed(schema=HighFidelityParams, data="{slip: false, seed: 3, mass: {payload_mass: 5000.0}}")
    assert params.slip is False and params.seed == 3 and params.mass.payload_mass == 5000.0
    assert params.tire.friction_coefficient == HighFidelityParams().tire.friction_coefficient


def _with(group: str, **changes) -> HighFidelityParams:
    """Default parameters with ``changes`` in group ``group`` ("" for the top level)."""
    params = HighFidelityParams()
    if not group:
        return dataclasses.replace(params, **changes)
    return dataclasses.replace(params, **{group: dataclasses.replace(getattr(params, group), **changes)})


# (case id, parameters, expected message regex): validate_tree names the whole field path.
BAD_PARAMS = [
    pytest.param(
        _with("steering", time_constant=-1.0),
        r"^settings: steering\.time_constant: must be > 0",
        id="steering-time-constant-negative",
    ),
    pytest.param(
        _with("mass", rear_body_mass=0.0),
        r"^settings: mass\.rear_body_mass: must be > 0, got 0\.0$",
        id="mass-rear-body-zero",
    ),
    pytest.param(
        _with("mass", payload_mass=-30000.0),
        r"^settings: mass\.payload_mass: must be >= 0, got -30000\.0$",
        id="mass-payload-negative",
    ),
    pytest.param(
        _with("tire", friction_coefficient=float("inf")),
        r"^settings: tire\.friction_coefficient: must be a finite number, got inf$",
        id="tire-friction-inf",
    ),
    pytest.param(
        _with("drivetrain", wheel_power=1e-9),
        r"^settings: drivetrain\.wheel_power: must be >= 1e-06",
        id="drivetrain-power-subnormal",
    ),
    pytest.param(
        _with("ground", slope_wavelength_max=5.0),
        r"^settings: ground\.slope_wavelength_max: must be >= slope_wavelength_min$",
        id="ground-wavelengths-crossed",
    ),
    pytest.param(
        _with("ground", slope_modes=-1),
        r"^settings: ground\.slope_modes: must be >= 0, got -1$",
        id="ground-slope-modes-negative",
    ),
    pytest.param(
        _with("noise", period=0.0), r"^settings: noise\.period: must be > 0, got 0\.0$", id="noise-period-zero"
    ),
    pytest.param(_with("", seed=-1), r"^settings: seed: must be >= 0, got -1$", id="seed-negative"),
]


@pytest.mark.parametrize("params, message", BAD_PARAMS)
def test_bad_params_are_refused_with_the_field_path(params, message):
    with pytest.raises(ValueError, match=message):
        validate_tree(params, source="settings")


def test_force_signals_follow_the_context_they_are_evaluated_in():
    # The signals come from one cache entry per context: it must be recomputed when the state
    # changes, and, with the lags off (the demands act at once), when the command changes.
    lagged = make_highfidelity_plant(VEHICLE, ideal(), payload_until_s=EMPTY)
    context = lagged.CreateDefaultContext()
    lagged.GetInputPort("traction_cmd").FixValue(context, [20_000.0])
    lagged.GetInputPort("articulation_rate_cmd").FixValue(context, [0.0])
    force = lagged.GetOutputPort("traction_force")
    assert force.Eval(context)[0] == 0.0  # the drivetrain lag starts at rest
    state = HighFidelityState(context.get_continuous_state_vector().CopyToVector())
    state.traction_level = 0.05
    context.SetContinuousState(np.asarray(state))
    assert force.Eval(context)[0] == pytest.approx(0.05 * HighFidelityParams().drivetrain.max_traction_force)

    direct = make_highfidelity_plant(VEHICLE, ideal(lags=False), payload_until_s=EMPTY)
    context = direct.CreateDefaultContext()
    command = direct.GetInputPort("traction_cmd")
    direct.GetInputPort("articulation_rate_cmd").FixValue(context, [0.0])
    force = direct.GetOutputPort("traction_force")
    assert direct.HasDirectFeedthrough(command.get_index(), force.get_index())
    for value in (20_000.0, 30_000.0):
        command.FixValue(context, [value])
        assert force.Eval(context)[0] == value  # below every limit at rest


def _kinematic_pair(params, duration):
    """The HF plant and the kinematic ArticulatedVehicle driven by the HF plant's own v and gdot."""
    times = np.array([0.0, 3.0, duration + 1.0])
    # Speed rises to ~0.8 m/s in 3 s, then the force roughly balances rolling resistance.
    forces = [15_000.0, 10_000.0, 10_000.0]
    builder = DiagramBuilder()
    plant = builder.AddSystem(make_highfidelity_plant(VEHICLE, params, payload_until_s=EMPTY))
    force = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, np.array([forces]))))
    # Gentle articulation: one sine period over the run, |gamma| <= 0.05 * 20 / pi = 0.32 rad.
    t = np.linspace(0.0, duration + 1.0, 201)
    rate = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.CubicShapePreserving(t, [0.05 * np.sin(2 * np.pi * t / duration)]))
    )
    builder.Connect(force.get_output_port(), plant.GetInputPort("traction_cmd"))
    builder.Connect(rate.get_output_port(), plant.GetInputPort("articulation_rate_cmd"))
    kinematic = builder.AddSystem(ArticulatedVehicle(params=VEHICLE))
    mux = builder.AddSystem(Multiplexer([1, 1]))
    builder.Connect(plant.GetOutputPort("true_speed"), mux.get_input_port(0))
    builder.Connect(plant.GetOutputPort("articulation_rate"), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), kinematic.GetInputPort("u"))
    hf_log = LogVectorOutput(plant.GetOutputPort("true_state"), builder, 0.05)
    kin_log = LogVectorOutput(kinematic.GetOutputPort("state"), builder, 0.05)
    speed_log = LogVectorOutput(plant.GetOutputPort("true_speed"), builder, 0.05)
    slip_log = LogVectorOutput(plant.GetOutputPort("slip_velocities"), builder, 0.05)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    logs = [log.FindLog(context) for log in (hf_log, kin_log, speed_log, slip_log)]
    return logs[0].sample_times(), *(log.data().T for log in logs)


@pytest.mark.parametrize("lags", [False, True])
def test_without_slip_and_disturbances_the_pose_follows_the_kinematic_model(lags):
    # Both plants integrate eq. (1) for the same v and gdot in one diagram (same integrator steps),
    # so the only admissible difference is round-off and the error-controlled integration of
    # identical equations: 1 mm over ~15 m of travel (the paper's tracking errors are ~0.1 m).
    # The lags change v and gdot, not the kinematics, so the match holds with them on too.
    t, hf, kin, speed, _ = _kinematic_pair(ideal(lags=lags), duration=20.0)
    assert 0.5 < speed[-1, 0] < 1.2  # low speed, as the brief's comparison asks
    assert np.max(np.abs(hf[:, 3])) > 0.1  # it did articulate
    assert np.max(np.linalg.norm(hf[:, :2] - kin[:, :2], axis=1)) < 1e-3
    assert np.max(np.abs(hf[:, 2:] - kin[:, 2:])) < 1e-5


def test_lateral_slip_turns_the_heading_by_the_integral_of_the_slip_term():
    # theta_HF' - theta_kin' = (vy_f - vy_r cos gamma) / (L_r cos gamma + L_f) exactly (same v, gamma,
    # gdot), so the heading difference must equal that integral up to the log's trapezoid error.
    t, hf, kin, speed, slip = _kinematic_pair(ideal(slip=True), duration=20.0)
    gamma = hf[:, 3]
    rate = (slip[:, 1] - slip[:, 0] * np.cos(gamma)) / (VEHICLE.L_r * np.cos(gamma) + VEHICLE.L_f)
    predicted = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    dtheta = hf[:, 2] - kin[:, 2]
    assert np.max(np.abs(dtheta)) > 1e-5  # slip is active
    assert np.max(np.abs(dtheta - predicted)) < 0.05 * np.max(np.abs(dtheta)) + 1e-6
    # Position: |dp'| <= |v| |dtheta| + |vy_r|, so |dp(t)| is bounded by its integral.
    bound_rate = np.abs(speed[:, 0]) * np.abs(dtheta) + np.abs(slip[:, 0])
    bound = np.concatenate([[0.0], np.cumsum(0.5 * (bound_rate[1:] + bound_rate[:-1]) * np.diff(t))])
    deviation = np.linalg.norm(hf[:, :2] - kin[:, :2], axis=1)
    assert np.all(deviation <= 1.05 * bound + 1e-4)
    assert deviation[-1] < 0.05  # centripetal slip at < 1 m/s is a few mm/s: centimetres over 20 s


def test_steady_cornering_slip_matches_the_tire_law():
    # Constant articulation 0.3 rad at ~2 m/s: q_r -> -(mu N_r / C_r) artanh(m_r a_y / (mu N_r)).
    params = ideal(slip=True)
    hold = 0.05 * (HighFidelityParams().mass.operating_mass) * GRAVITY  # about the rolling resistance
    r = run(params, [0.0], [[hold, 0.0]], 6.0, initial_state=(0, 0, 0, 0.3), initial_speed=2.0, log_period=0.05)
    v = r.true_speed[-1]
    gamma = r.true_state[-1, 3]
    a_y = v * v * math.sin(gamma) / (VEHICLE.L_r * math.cos(gamma) + VEHICLE.L_f)
    plant = HighFidelityWheelLoader(vehicle=VEHICLE, params=params, payload_until_s=EMPTY)
    N_r, _ = plant.normal_loads(10.0)
    tire = params.tire
    C = (
        tire.cornering_coefficient
        * tire.cornering_reference_load
        * (N_r / tire.cornering_reference_load) ** (tire.cornering_load_exponent)
    )
    mu_N = tire.friction_coefficient * N_r
    expected = -v * (mu_N / C) * math.atanh(N_r / GRAVITY * a_y / mu_N)
    assert v > 1.5
    # Speed drifts slowly (force ~ rolling resistance); with the relaxation time sigma / v = 0.25 s
    # the slip lags its steady state by well under 2 %.
    assert r.slip_velocities[-1, 0] == pytest.approx(expected, rel=0.02)
    assert r.slip_velocities[-1, 0] < 0.0  # outward, away from the turn centre


def test_payload_slows_the_speed_response_by_the_mass_ratio():
    # F = 30 kN step from rest on flat ground, gamma = 0: after the drivetrain lag (3 s = 6 tau)
    # a = (F - c_rr m g) / M with M = m + m_rot, below every traction limit.
    params = ideal()
    force = 30_000.0
    runs = {
        name: run(params, [0.0], [[force, 0.0]], 4.0, payload_until_s=until, log_period=0.01)
        for name, until in (("empty", EMPTY), ("loaded", LOADED))
    }
    for name, payload in (("empty", 0.0), ("loaded", params.mass.payload_mass)):
        r = runs[name]
        i3, i4 = np.searchsorted(r.time, [3.0, 4.0])
        accel = (r.true_speed[i4] - r.true_speed[i3]) / (r.time[i4] - r.time[i3])
        mass = params.mass.operating_mass + payload
        expected = (force - params.tire.rolling_resistance * mass * GRAVITY) / effective_mass(
            0.0, payload, params.mass, VEHICLE
        )
        assert accel == pytest.approx(expected, rel=0.01), name  # residual lag e^-6 = 0.25 % of F
    assert runs["loaded"].true_speed[-1] < 0.75 * runs["empty"].true_speed[-1]


def test_payload_is_dumped_after_payload_until_s():
    params = ideal()
    plant = make_highfidelity_plant(VEHICLE, params, payload_until_s=20.0)
    assert plant.payload_on_board(19.9) == params.mass.payload_mass
    assert plant.payload_on_board(20.0 + params.mass.dump_duration_s) == 0.0
    loaded, empty = plant.normal_loads(0.0), plant.normal_loads(30.0)
    assert loaded[1] > empty[1] + params.mass.payload_mass * GRAVITY  # payload ahead of the front axle
    assert loaded[0] < empty[0]  # ... lightens the rear
    assert sum(loaded) == pytest.approx(GRAVITY * (params.mass.operating_mass + params.mass.payload_mass))


@pytest.fixture(scope="module")
def saturating_run():
    """All effects on; huge alternating force and rate commands; loaded for the first 10 s."""
    times = np.arange(0.0, 24.0, 1.5)
    sign = np.where(np.arange(len(times)) % 2 == 0, 1.0, -1.0)
    signs_rate = np.where(np.arange(len(times)) % 3 == 0, 1.0, -1.0)
    commands = np.column_stack([1e7 * sign, 10.0 * signs_rate])
    params = HighFidelityParams(measurement_noise=True)
    return params, run(params, times, commands, 24.0, payload_until_s=10.0, log_period=0.01)


def test_saturating_commands_stay_finite(saturating_run):
    _, r = saturating_run
    for name in (
        "true_state",
        "state",
        "true_speed",
        "speed",
        "articulation_rate",
        "traction_force",
        "brake_force",
        "slip_velocities",
    ):
        assert np.all(np.isfinite(getattr(r, name))), name
    assert np.max(np.abs(r.true_speed)) > 3.0  # it did drive hard both ways


def test_actuator_limits_hold_under_saturating_commands(saturating_run):
    params, r = saturating_run
    steer, drive, mu = params.steering, params.drivetrain, params.tire.friction_coefficient
    assert np.max(np.abs(r.articulation_rate)) <= steer.max_rate + 1e-12
    assert np.max(np.abs(r.articulation_rate)) > 0.99 * steer.max_rate
    assert np.max(np.abs(r.true_state[:, 3])) <= steer.stop_angle + 1e-9
    weight = GRAVITY * (params.mass.operating_mass + r.payload_mass)
    limit = np.minimum.reduce(
        [
            np.full_like(weight, drive.max_traction_force),
            mu * weight,
            drive.wheel_power / np.maximum(np.abs(r.true_speed), drive.power_speed_floor),
        ]
    )
    assert np.all(np.abs(r.traction_force) <= limit * (1 + 1e-12))
    # The friction limit and the power limit each bound the force somewhere in the run.
    assert np.any(np.abs(r.traction_force) > 0.999 * mu * weight)
    power_bound = np.abs(r.true_speed) > drive.wheel_power / (mu * weight)
    assert np.any(np.abs(r.traction_force[power_bound]) * np.abs(r.true_speed[power_bound]) > 0.99 * drive.wheel_power)
    assert np.all(np.abs(r.brake_force) <= np.minimum(drive.max_brake_force, mu * weight) * (1 + 1e-12))
    # Brakes only oppose the motion.
    assert np.all(r.brake_force * r.true_speed <= 0.0)


def test_brake_stops_then_a_negative_command_reverses():
    times, commands = [0.0, 4.0], [[30_000.0, 0.0], [-40_000.0, 0.0]]
    r = run(ideal(), times, commands, 12.0, log_period=0.01)
    v = r.true_speed
    braking = (r.time > 4.3) & (v > 0.3)
    assert v[np.searchsorted(r.time, 4.0)] > 2.0
    assert np.all(r.brake_force[braking] < -20_000.0)  # the brake acts while moving forward
    assert np.all(r.traction_force[braking] > -1e3)  # ... and the drivetrain does not push back
    assert v[-1] < -0.5  # at rest the negative command drives in reverse


def test_same_seed_same_run_other_seed_other_run():
    times = [0.0, 3.0, 8.0]
    commands = [[25_000.0, 0.1], [12_000.0, -0.1], [12_000.0, 0.05]]
    params = HighFidelityParams(measurement_noise=True)
    a, b, c = (run(params, times, commands, 12.0, seed=s) for s in (0, 0, 1))
    assert np.array_equal(a.true_state, b.true_state) and np.array_equal(a.state, b.state)
    assert np.max(np.linalg.norm(a.true_state[:, :2] - c.true_state[:, :2], axis=1)) > 1e-3
    assert np.max(np.abs(a.state - c.state)) > 1e-3


def test_at_rest_with_zero_command_nothing_creeps():
    # All effects on: the regularised rolling resistance, brake and slip vanish at v = 0 and the
    # cross-slope acts through the slip velocity |v| q, so the true pose must not move at all.
    params = HighFidelityParams(measurement_noise=True)
    x0 = (2.0, -1.0, 0.7, 0.2)
    r = run(params, [0.0], [[0.0, 0.0]], 10.0, payload_until_s=5.0, initial_state=x0, log_period=0.1)
    assert np.max(np.abs(r.true_state - np.asarray(x0))) < 1e-12
    assert np.max(np.abs(r.true_speed)) < 1e-12
    assert np.max(np.abs(r.state - r.true_state)) > 1e-3  # the measurement is noisy


def test_measurement_noise_has_the_configured_spread_and_true_outputs_none():
    params = HighFidelityParams(measurement_noise=True)
    r = run(params, [0.0], [[0.0, 0.0]], 20.0, log_period=params.noise.period)
    error = np.column_stack([r.state - r.true_state, r.speed - r.true_speed])
    sigma = np.array(
        [
            params.noise.position,
            params.noise.position,
            params.noise.heading,
            params.noise.articulation,
            params.noise.speed,
        ]
    )
    # ~2000 independent samples: the sample std is within ~2 % (1 / sqrt(2 n)) of sigma; 10 % is safe.
    assert np.std(error, axis=0) == pytest.approx(sigma, rel=0.1)
    assert np.abs(np.mean(error, axis=0)) == pytest.approx(np.zeros(5), abs=0.15 * sigma.max())
    quiet = run(dataclasses.replace(params, measurement_noise=False), [0.0], [[0.0, 0.0]], 2.0)
    assert np.array_equal(quiet.state, quiet.true_state)


def test_articulation_follows_a_rate_limited_first_order_lag_up_to_the_stop():
    params = ideal()
    steer = params.steering
    r = run(params, [0.0], [[0.0, 1.0]], 3.0, log_period=0.01)
    # The 1 rad/s command is cut to the flow limit; omega(t) = omega_max (1 - exp(-t / tau)).
    i = np.searchsorted(r.time, steer.time_constant)
    assert r.articulation_rate[i] == pytest.approx(steer.max_rate * (1 - math.exp(-1.0)), rel=0.01)
    # At 0.3 rad/s the stop (0.45 rad) is reached after ~1.7 s; then the rate fades to zero.
    assert r.true_state[-1, 3] == pytest.approx(steer.stop_angle, abs=1e-3)
    assert abs(r.articulation_rate[-1]) < 1e-3
