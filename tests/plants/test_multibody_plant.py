"""The multibody plant (``wl_drake.plants.multibody``): the issue's invariants and the plant contract.

Each run is short (a few seconds simulated at the default 5 ms step); the whole planned cycle is
marked slow. The invariants run in both tyre modes (``MODES``: Drake's point contact, and the tyre
model on point contact). The measured numbers are in docs/multibody_plant.md.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from wl_drake.control import SpeedController
from wl_drake.model import VehicleParams, rear_to_front
from wl_drake.plants import PLANT_INPUT_PORTS, PLANT_OUTPUT_PORTS, Plant
from wl_drake.plants.highfidelity.physics import payload_fraction
from wl_drake.plants.multibody import MultibodyParams, make_multibody_plant, rest_pose, static_axle_loads
from wl_drake.plants.multibody.harness import run_open_loop
from wl_drake.plants.multibody.invariants import (
    articulation_sweep,
    coulomb_articulation,
    creep_at_rest,
    kinematic_gap,
    payload_response,
)
from wl_drake.plants.multibody.settle import settle_sinks
from wl_drake.plants.multibody.tyres import (
    TYRE_OUTPUTS,
    Contact,
    brush_factor,
    relaxation_step,
    sliding_return,
    tyre_step,
)

pytestmark = pytest.mark.unit

VEHICLE = VehicleParams()
LOADED, EMPTY = 1e3, -1e3
"""``payload_until_s`` that keeps the payload on board throughout, or never."""
MODES = {"contact": {"tyres": "contact", "contact_model": "point"}, "tyre": {"tyres": "tyre", "contact_model": "point"}}
"""The tyre modes the invariants run in: Drake's point contact, and the tyre model on point contact."""


def plant_with(payload_until_s: float = LOADED, **changes):
    return make_multibody_plant(
        VEHICLE, dataclasses.replace(MultibodyParams(), **changes), payload_until_s=payload_until_s
    )


def test_the_default_is_the_tyre_model():
    """Issue 16: the tyre mode is the default when the 40 s cycle runs at >= 5x with it (measured 6x on
    the planned cycle's inputs, 5.3x closed loop with LPV-MPC, on a loaded machine; docs/multibody_plant.md)."""
    params = MultibodyParams()
    assert (params.tyres, params.contact_model, params.time_step) == ("tyre", "point", 0.005)


@pytest.mark.parametrize(
    "change, field",
    [
        (dict(time_step=0.0), "time_step"),
        (dict(contact_model="tyre"), "contact_model"),
        (dict(discrete_contact_approximation="tamsi"), "discrete_contact_approximation"),
        (dict(wheels=dataclasses.replace(MultibodyParams().wheels, radius=math.nan)), r"wheels\.radius"),
        (dict(tyres="brush"), "tyres"),
        (dict(tyres="tyre", contact_model="hydroelastic"), "contact_model"),
        (dict(tyres="tyre", time_step=0.02), "time_step"),
        (
            dict(tyre=dataclasses.replace(MultibodyParams().tyre, lateral_relaxation_length=0.0)),
            r"tyre\.lateral_relaxation_length",
        ),
        (
            dict(tyre=dataclasses.replace(MultibodyParams().tyre, longitudinal_damping_ratio=2.0)),
            r"tyre\.longitudinal_damping_ratio",
        ),
    ],
)
def test_bad_parameters_name_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        plant_with(**change)


def test_bad_seed_names_the_field():
    with pytest.raises(ValueError, match="seed"):
        make_multibody_plant(VEHICLE, payload_until_s=0.0, seed=-1)


def test_bad_group_parameter_names_its_path():
    params = MultibodyParams()
    params.bodies.wheel_mass = -1.0
    with pytest.raises(ValueError, match=r"bodies\.wheel_mass"):
        make_multibody_plant(VEHICLE, params, payload_until_s=0.0)


@pytest.mark.parametrize("mode", MODES)
def test_ports_name_and_no_direct_feedthrough(mode):
    """(f) The interface's ports, and no output of the plant feeds through an input (not only the
    contract's: the MultibodyPlant's outputs are sampled, the actuators' and the tyres' read their state
    and the plant's sampled outputs). The tyre mode adds no port."""
    plant = plant_with(**MODES[mode])
    assert plant.num_output_ports() == plant_with(**MODES["contact"]).num_output_ports()
    assert isinstance(plant, Plant)
    assert plant.get_name() == "plant"
    assert sorted(plant.get_input_port(i).get_name() for i in range(plant.num_input_ports())) == sorted(
        PLANT_INPUT_PORTS
    )
    for name in PLANT_OUTPUT_PORTS + ("query", "articulation_rate"):
        assert plant.HasOutputPort(name), name
    for i in range(plant.num_input_ports()):
        for o in range(plant.num_output_ports()):
            assert not plant.HasDirectFeedthrough(i, o), (
                plant.get_input_port(i).get_name(),
                plant.get_output_port(o).get_name(),
            )


def test_set_initial_state_round_trip():
    plant = plant_with()
    context = plant.CreateDefaultContext()
    x = np.array([3.0, 4.0, -0.5, 0.1])
    plant.set_initial_state(context, x, -1.2)

    def out(name):
        return plant.GetOutputPort(name).Eval(context)

    # The pose is read back through a quaternion: 1e-12 of rounding, not exact as in the ODE plants.
    np.testing.assert_allclose(out("true_state"), x, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(out("state"), x, rtol=0.0, atol=1e-12)
    assert out("true_speed")[0] == pytest.approx(-1.2, abs=1e-12)
    np.testing.assert_allclose(out("front_state"), rear_to_front(x, VEHICLE), rtol=0.0, atol=1e-12)
    plant.set_initial_state(context, x)
    assert out("true_speed")[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("until", [LOADED, EMPTY], ids=["loaded", "empty"])
def test_rests_on_its_tyres_without_a_drop(until):
    """Placed at the static sinks, the chassis neither drops nor bounces: < 0.2 mm of heave in 1 s
    (a 1 cm misplacement would swing ~1 cm), and the analytic point-contact sinks are what a settling
    run from a 1.3-3 cm drop finds, to 0.2 mm (the pitch carries the CGs ~5 mm forward, which the
    formula leaves out: 0.13 mm loaded)."""
    plant = plant_with(until)
    context = plant.CreateDefaultContext()
    for name in PLANT_INPUT_PORTS:
        plant.GetInputPort(name).FixValue(context, [0.0])
    plant.set_initial_state(context, (0.0, 0.0, 0.0, 0.0))
    model = plant.model
    mbp_context = plant.GetSubsystemContext(model.plant, context)
    heights = []
    simulator = Simulator(plant, context)
    for k in range(1, 21):
        simulator.AdvanceTo(0.05 * k)
        heights.append(model.rear.EvalPoseInWorld(mbp_context).translation()[2])
    start = plant.params.wheels.radius - plant.rest_sinks(plant.payload_on_board(0.0))[0]
    assert np.max(np.abs(np.array(heights) - start)) < 2e-4
    payload = plant.payload_on_board(0.0)
    stiff = 2.0 * plant.axle_stiffness(payload)[0]
    np.testing.assert_allclose(settle_sinks(plant, payload, (stiff, stiff)), plant.rest_sinks(payload), atol=2e-4)


def test_rest_pose_balances_the_weight():
    """The plane of sinks carries the weight with its moments: straight it is the axle-load formula,
    articulated the left/right loads differ (the front frame's CG swings to one side)."""
    params = MultibodyParams()
    k = 1.5e6
    straight = rest_pose(params, VEHICLE, 6000.0, 0.0, (k, k))
    N_r, N_f = static_axle_loads(params, VEHICLE, 6000.0)
    np.testing.assert_allclose(straight.wheel_sinks, [N_r / 2 / k] * 2 + [N_f / 2 / k] * 2, rtol=1e-12)
    assert straight.roll == pytest.approx(0.0, abs=1e-15)
    turned = rest_pose(params, VEHICLE, 6000.0, 0.3, (k, k))
    assert k * sum(turned.wheel_sinks) == pytest.approx(N_r + N_f)
    assert turned.wheel_sinks[2] > turned.wheel_sinks[3]  # turned left: the front-left tyre carries more
    assert turned.roll < 0.0  # left side down


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("until", [LOADED, EMPTY], ids=["loaded", "empty"])
def test_no_creep_at_rest(until, mode):
    """(b) Zero commands at rest, straight: < 1 mm of motion in 10 s (measured 0.07 / 0.01 mm loaded /
    empty in both modes: point contact's friction regularisation, or the tyres' tread springs, taking
    up the load in the first steps)."""
    creep = creep_at_rest(plant_with(until, **MODES[mode]))
    assert creep.moved_m < 1e-3
    assert max(creep.heading_rad, creep.articulation_rad) < 1e-4


def test_tyre_model_does_not_creep_articulated_at_rest():
    """(b') At gamma = 0.2 the frames' weights pull the tyres sideways; the tread springs hold them (measured
    0.48 mm loaded in 10 s; point contact's discrete friction chatters to 1.5 mm)."""
    creep = creep_at_rest(plant_with(LOADED, **MODES["tyre"]), pose=(3.0, 4.0, 0.5, 0.2))
    assert creep.moved_m < 1e-3


# Bounds on the rear axle's push, by payload: empty the 0.2 m; loaded what Coulomb friction
# gives (coulomb_articulation, 0.284 m), 10 % over it for point contact and 0.5 m for the tyre model,
# whose brush saturates gradually, so that the light rear tyres slide early (docs/multibody_plant.md).
SWEEP_BOUNDS = {("empty", "contact"): 0.2, ("empty", "tyre"): 0.2, ("loaded", "contact"): 0.31, ("loaded", "tyre"): 0.5}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("payload", ["empty", "loaded"])
def test_articulating_at_standstill_with_braked_wheels(payload, mode):
    """(c) -0.4 -> 0.4 rad at the flow limit, wheels held: the articulation follows its servo's reference
    within 0.05 rad and the tyres' scrub pushes the rear axle. Measured (contact / tyre): empty 0.134 /
    0.161 m, loaded 0.289 / 0.460 m; the error 0.008-0.010 rad."""
    sweep = articulation_sweep(plant_with(EMPTY if payload == "empty" else LOADED, **MODES[mode]))
    assert sweep.max_error_rad <= 0.05
    assert sweep.final_articulation_rad == pytest.approx(0.4, abs=0.01)
    assert sweep.rear_axle_moved_m <= SWEEP_BOUNDS[payload, mode]


def test_coulomb_friction_pushes_the_loaded_rear_axle_past_the_bound():
    """Why (c) cannot hold loaded: a rigid machine on Coulomb point contacts with locked wheels, quasi-static,
    moves the rear axle 0.174 m empty but 0.284 m loaded (front axle 70 % of 255 kN; mu cancels). Point
    contact, which is Coulomb friction, follows it loaded to 2 %."""
    params = MultibodyParams()
    empty, _ = coulomb_articulation(params, VEHICLE, 0.0)
    loaded, heading = coulomb_articulation(params, VEHICLE, params.bodies.payload_mass)
    assert empty == pytest.approx(0.174, abs=0.005)
    assert loaded == pytest.approx(0.284, abs=0.005) and loaded > 0.2
    assert heading == pytest.approx(-0.505, abs=0.01)  # the light rear frame takes 63 % of the articulation
    sweep = articulation_sweep(plant_with(LOADED, **MODES["contact"]))
    assert sweep.rear_axle_moved_m == pytest.approx(loaded, rel=0.05)


def test_payload_is_on_board_until_payload_until_s_then_dumped_in_steps():
    """The high-fidelity plant's eq. (H1) in ``dump_steps`` steps: loaded until t_u, each step's
    mass the linear dump's at the end of the step, empty from t_u + T_d."""
    plant = plant_with(10.0)
    bodies = plant.params.bodies
    step = bodies.dump_duration_s / bodies.dump_steps
    assert plant.payload_on_board(10.0 - 1e-9) == bodies.payload_mass
    for k in range(bodies.dump_steps):
        t = 10.0 + k * step
        expected = bodies.payload_mass * payload_fraction(t + step, 10.0, bodies.dump_duration_s)
        assert plant.payload_on_board(t + 0.5 * step) == pytest.approx(expected)
    assert plant.payload_on_board(10.0 + bodies.dump_duration_s) == 0.0
    assert plant.payload_change_times()[0] == 10.0


def test_a_shift_loads_and_dumps_the_payload_through_the_context():
    """The dump time t_u is a parameter in the Context (a shift moves it at every load and dump): two
    contexts of one plant hold their own, and ``advance_to`` dumps at the context's t_u."""
    plant = plant_with(10.0)
    full = plant.params.bodies.payload_mass
    body = plant.model.payload
    loaded, dumped = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    mbp = plant.model.plant
    plant.set_initial_state(loaded, [0.0, 0.0, 0.0, 0.0])
    plant.set_initial_state(dumped, [0.0, 0.0, 0.0, 0.0])
    plant.set_payload_until(dumped, -100.0)
    assert body.get_mass(plant.GetSubsystemContext(mbp, dumped)) == 0.0
    assert body.get_mass(plant.GetSubsystemContext(mbp, loaded)) == full
    assert plant.payload_until(loaded) == 10.0
    # Loaded for good (inf), then dumped from t = 0.2 s: empty once the dump's steps have passed.
    for name in ("traction_cmd", "articulation_rate_cmd"):
        plant.GetInputPort(name).FixValue(dumped, [0.0])
    simulator = Simulator(plant, dumped)
    plant.set_payload_until(dumped, math.inf)
    assert body.get_mass(plant.GetSubsystemContext(mbp, dumped)) == full
    plant.advance_to(simulator, 0.2)
    assert body.get_mass(plant.GetSubsystemContext(mbp, dumped)) == full
    plant.set_payload_until(dumped, 0.2)
    plant.advance_to(simulator, 0.2 + plant.params.bodies.dump_duration_s + 0.01)
    assert body.get_mass(plant.GetSubsystemContext(mbp, dumped)) == 0.0
    assert plant.total_mass(dumped) == pytest.approx(plant.total_mass(loaded) - full)
    with pytest.raises(ValueError, match="NaN"):
        plant.set_payload_until(dumped, math.nan)


@pytest.mark.parametrize("mode", MODES)
def test_payload_change_shows_in_the_mass_and_the_speed_response(mode):
    """(d) Dumped at 2 s while driving at a constant 25 kN: CalcTotalMass goes 26 t -> 20 t and the
    acceleration grows as the net force over the mass predicts (the rolling resistance scales with
    the weight, so the net force changes too; measured x1.70 in both modes, predicted x1.69)."""
    plant = plant_with(2.0, **MODES[mode])
    response = payload_response(plant, command=25_000.0)
    params = plant.params
    operating = params.bodies.operating_mass()
    assert response.mass_before_kg == pytest.approx(operating + params.bodies.payload_mass)
    assert response.mass_after_kg == pytest.approx(operating)
    wheels = 4 * params.bodies.wheel_axle_inertia / (params.wheels.radius - 0.03) ** 2  # rotating mass, ~3 cm sink

    def predicted(payload, lagged):
        load = sum(static_axle_loads(params, VEHICLE, payload))
        return (25_000.0 * lagged - params.wheels.rolling_resistance * load) / (load / 9.81 + wheels)

    # The traction lag (tau_t) is at 1 - exp(-1.75 / tau_t) mid-window before the dump, complete after it.
    lag = 1.0 - math.exp(-1.75 / params.drivetrain.traction_time_constant)
    # 5 %: the wheels' rolling radii, the pitch transient of the dump.
    assert response.acceleration_after / response.acceleration_before == pytest.approx(
        predicted(0.0, 1.0) / predicted(params.bodies.payload_mass, lag), rel=0.05
    )


@pytest.mark.parametrize("mode", MODES)
def test_saturating_commands_never_give_nan(mode):
    """(e) Traction and articulation commands far beyond every limit, infinite and NaN, switching
    each second: the state stays finite and the articulation within its stops."""
    commands = [
        [1e9, 50.0],
        [-1e9, -50.0],
        [math.inf, math.inf],
        [-math.inf, -math.inf],
        [math.nan, math.nan],
        [2e5, 1.0],
        [-2e5, -1.0],
        [0.0, 0.0],
    ]
    plant = plant_with(3.0, **MODES[mode])
    log = run_open_loop(
        plant,
        times=np.arange(len(commands), dtype=float),
        commands=commands,
        duration=float(len(commands)),
        log_period=0.05,
    )
    for name, values in log.signals.items():
        assert np.all(np.isfinite(values)), name
    assert np.abs(log.signals["true_state"][:, 3]).max() <= plant.params.steering.stop_angle + 0.01
    assert np.abs(log.signals["true_speed"]).max() < 10.0


def test_measurement_noise_is_seeded():
    params = dataclasses.replace(MultibodyParams(), measurement_noise=True)
    runs = [
        run_open_loop(
            make_multibody_plant(VEHICLE, params, payload_until_s=LOADED, seed=seed),
            times=[0.0],
            commands=[[20_000.0, 0.05]],
            duration=1.0,
            log_period=0.1,
        )
        for seed in (3, 3, 4)
    ]
    np.testing.assert_array_equal(runs[0].signals["state"], runs[1].signals["state"])
    assert not np.array_equal(runs[0].signals["state"], runs[2].signals["state"])
    np.testing.assert_array_equal(runs[0].signals["true_state"], runs[2].signals["true_state"])
    noise = runs[0].signals["state"][:, :2] - runs[0].signals["true_state"][:, :2]
    assert 0.0 < np.std(noise) < 3 * params.noise.position


@pytest.mark.slow
def test_kinematic_model_follows_the_point_contact_plant_over_the_planned_cycle(default_plan):
    """(a) The planned cycle's inputs through the speed controller, open loop: the kinematic model
    fed the plant's measured speed and articulation rate stays within 5 cm of the plant's rear axle
    (measured 2.1 cm at the default 5 ms step: the lateral slip Drake's regularised friction allows,
    ~1e-3 m/s, growing with the time step)."""
    params = dataclasses.replace(MultibodyParams(), **MODES["contact"])
    plant = make_multibody_plant(default_plan.vehicle_params(), params, payload_until_s=default_plan.half_duration)
    gap = kinematic_gap(plant, default_plan, SpeedController())
    assert gap.max_gap_m < 0.05
    assert gap.travelled_m > 20.0  # the cycle was driven, not stood through
    assert gap.log.total_mass == pytest.approx(params.bodies.operating_mass())  # dumped at the truck


@pytest.mark.slow
def test_kinematic_model_and_the_tyre_model_over_the_planned_cycle(default_plan):
    """(a) in the tyre mode: the tyres' slip angles make the kinematic replay drift from the plant, which is
    what the mode is for (measured 11.9 cm over 28.6 m at 5 ms; 9.4 cm at 10 ms, 13.5 cm at 2.5 ms: the
    discrete plant is first order in time). Bounded, so that a lost tyre force would show."""
    params = dataclasses.replace(MultibodyParams(), **MODES["tyre"])
    plant = make_multibody_plant(default_plan.vehicle_params(), params, payload_until_s=default_plan.half_duration)
    gap = kinematic_gap(plant, default_plan, SpeedController())
    assert 0.05 < gap.max_gap_m < 0.2
    assert gap.travelled_m > 20.0
    assert gap.log.total_mass == pytest.approx(params.bodies.operating_mass())


# -- the tyre model (wl_drake.plants.multibody.tyres) --------------------------------------------------


def test_brush_factor_is_the_parabolic_pressure_brush():
    """|F| / (mu N) = s - s^2/3 + s^3/27 up to full sliding at s = 3: slope 1 at 0, smooth into 1."""
    assert brush_factor(0.0) == 0.0
    assert brush_factor(1e-6) == pytest.approx(1e-6, rel=1e-5)
    assert brush_factor(3.0 - 1e-9) == pytest.approx(1.0, abs=1e-9) and brush_factor(10.0) == 1.0
    grid = np.linspace(0.0, 4.0, 401)
    assert np.all(np.diff([brush_factor(s) for s in grid]) >= 0.0)


def test_relaxation_step_is_regular_at_standstill_and_relaxes_when_rolling():
    """At V = 0 the deflection integrates the slip velocity (a spring); rolling it relaxes to -sigma v_s / V;
    the step is continuous in V through 0."""
    assert relaxation_step(0.01, 0.2, 0.0, 0.5, 0.005) == pytest.approx(0.01 - 0.001)
    assert relaxation_step(0.01, 0.2, 1e-12, 0.5, 0.005) == pytest.approx(relaxation_step(0.01, 0.2, 0.0, 0.5, 0.005))
    d = 0.0
    for _ in range(2000):
        d = relaxation_step(d, 0.02, 2.0, 0.5, 0.005)
    assert d == pytest.approx(-0.5 * 0.02 / 2.0, rel=1e-9)


def _steady(contact, steps=4000):
    p = MultibodyParams().tyre
    u = w = 0.0
    for _ in range(steps):
        u, w, F_x, F_y = tyre_step(p, 0.6, 250.0, 0.005, u, w, contact)
    return u, w, F_x, F_y


def _contact(slip_x, slip_y, rolling, load=50_000.0):
    return Contact(slip_x, slip_y, rolling, load, 0.78, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -0.78))


def test_tyre_step_has_the_linear_slip_stiffnesses_in_steady_rolling():
    """Rolling at 2 m/s with kappa = 0.1 % and alpha = 0.1 %: F_x = C_kappa kappa and F_y = -C_alpha tan(alpha),
    C_kappa = c_x N, C_alpha = c_alpha N_ref (N / N_ref)^e, to the brush's curvature (1 - s/3, s ~ 0.03)."""
    p, N = MultibodyParams().tyre, 50_000.0
    _, _, F_x, F_y = _steady(_contact(-0.002, 0.002, 2.0, N))
    assert F_x == pytest.approx(p.longitudinal_slip_stiffness * N * 0.001, rel=0.02)
    assert F_y == pytest.approx(-p.cornering_coefficient * N * 0.001, rel=0.02)  # N = N_ref here


def test_sliding_tyre_force_opposes_the_sliding_at_the_friction_limit():
    """A locked wheel dragged at 45 degrees at standstill: the force reaches mu N and opposes the slip velocity
    (Coulomb), although k_x ~ 3 k_y; the deflection stays on the sliding limit (no wind-up)."""
    u, w, F_x, F_y = _steady(_contact(0.1, 0.1, 0.0), steps=2000)
    assert math.hypot(F_x, F_y) == pytest.approx(0.6 * 50_000.0, rel=1e-6)
    assert math.atan2(F_y, F_x) == pytest.approx(math.atan2(-0.1, -0.1), abs=1e-3)  # vs 0.32 rad if rescaled
    p = MultibodyParams().tyre
    k_x = p.longitudinal_slip_stiffness * 50_000.0 / p.longitudinal_relaxation_length
    k_y = p.cornering_coefficient * 50_000.0 / p.lateral_relaxation_length
    assert math.hypot(k_x * u, k_y * w) == pytest.approx(3 * 0.6 * 50_000.0, rel=1e-6)
    assert u / w == pytest.approx(k_y / k_x, rel=1e-3)  # the deflection leans to the soft side, not the force
    assert sliding_return(1e-3, 0.0, k_x, k_y, 1e9) == (1e-3, 0.0)  # inside the limit: untouched


def test_tyre_mode_contact_carries_only_the_vertical_load():
    """Driving in the tyre mode: Drake's contact forces are normal (frictionless tyre geometry), the tyre
    model's loads carry the weight, and its longitudinal forces are the only horizontal forces, so they
    sum to the mass times the acceleration; turning, every tyre carries a side force."""
    plant = plant_with(LOADED, **MODES["tyre"])
    context = plant.CreateDefaultContext()
    plant.GetInputPort("traction_cmd").FixValue(context, [30_000.0])
    plant.GetInputPort("articulation_rate_cmd").FixValue(context, [0.0])
    plant.set_initial_state(context, (0.0, 0.0, 0.0, 0.0), 1.0)
    tyres = plant.GetSubsystemByName("tyres")
    simulator = Simulator(plant, context)

    def tyre_columns():
        values = tyres.GetOutputPort("tyre_state").Eval(tyres.GetMyContextFromRoot(context))
        return dict(zip(TYRE_OUTPUTS, np.reshape(values, (4, len(TYRE_OUTPUTS))).T))

    def speed():
        return plant.GetOutputPort("true_speed").Eval(context)[0]

    simulator.AdvanceTo(1.45)
    before = speed()
    simulator.AdvanceTo(1.5)
    columns, mid = tyre_columns(), speed()
    simulator.AdvanceTo(1.55)
    acceleration = (speed() - before) / 0.1
    mass = plant.total_mass(context)
    assert columns["N"].sum() == pytest.approx(mass * 9.81, rel=0.01)
    assert columns["F_x"].sum() == pytest.approx(mass * acceleration, rel=0.03)
    assert mid > 1.0 and acceleration > 0.2
    results = plant.GetOutputPort("contact_results").Eval(context)
    assert results.num_point_pair_contacts() == 4
    for i in range(4):
        info = results.point_pair_contact_info(i)
        force, normal = info.contact_force(), info.point_pair().nhat_BA_W
        assert np.linalg.norm(force - (force @ normal) * normal) < 1e-6 * np.linalg.norm(force)
    plant.GetInputPort("articulation_rate_cmd").FixValue(context, [0.2])
    simulator.AdvanceTo(2.5)
    assert np.all(np.abs(tyre_columns()["F_y"]) > 100.0)


@pytest.mark.parametrize("until", [LOADED, EMPTY], ids=["loaded", "empty"])
def test_tyre_model_understeers_where_point_contact_does_not(until):
    """Steady turning at 2 m/s and gamma = 0.3: the yaw rate against the kinematic model's. Point contact
    rolls without slip (1.0000); the tyres' slip angles make the loaded machine, 70 % on its front axle,
    understeer (measured 0.988) and leave the empty one, nearly balanced, neutral (0.9999)."""
    ratios = {}
    for mode, changes in MODES.items():
        log = run_open_loop(
            plant_with(until, **changes),
            times=[0.0, 1.0, 2.0],
            commands=[[2.0, 0.0], [2.0, 0.3], [2.0, 0.0]],
            duration=8.0,
            log_period=0.01,
            speed_controller=SpeedController(),
        )
        t, x, v = log.time, log.signals["true_state"], log.signals["true_speed"][:, 0]
        late = t > 5.0
        gamma = x[late, 3]
        kinematic = v[late] * np.sin(gamma) / (VEHICLE.L_r * np.cos(gamma) + VEHICLE.L_f)
        ratios[mode] = np.gradient(x[:, 2], t)[late].mean() / kinematic.mean()
    assert ratios["contact"] == pytest.approx(1.0, abs=1e-3)
    if until == LOADED:
        assert 0.975 < ratios["tyre"] < 0.995
    else:
        assert ratios["tyre"] == pytest.approx(1.0, abs=3e-3)
