r"""``HighFidelityWheelLoader``: a ~20 t articulated wheel loader in place of the paper's AGX Dynamics.

The paper (Sec. 4.1) evaluates its trackers on an AGX Dynamics model with a drivetrain, tire/soil
contact, slip and uneven ground. This module is the stand-in: one Drake ``LeafSystem`` that keeps the
articulated kinematic structure of :mod:`wl_drake.model.kinematics` (eq. 1) and adds the effects a tracker
designed on the kinematic model does not know about. ``docs/highfidelity_plant.md`` lists the
parameter values with their sources, the step responses and the measured simulation speed.

Ports (fixed; trackers and the speed controller rely on them)
--------------------------------------------------------------
inputs
    ``traction_cmd`` (N): longitudinal force at the wheels. Positive drives forward; a command that
    opposes the motion brakes; at rest or while reversing a negative command drives in reverse.
    ``articulation_rate_cmd`` (rad/s).
outputs
    ``state`` [x_r, y_r, theta, gamma] and ``speed`` (signed speed of the rear-axle centre along
    theta, m/s): MEASURED (with noise when ``measurement_noise`` is on); ``front_state`` [x_f, y_f,
    theta, gamma] computed from the measured ``state``; ``true_state``, ``true_speed`` (no noise);
    ``articulation_rate`` (actual gammadot, rad/s); ``traction_force`` (drive force at the wheels after
    its limits, N); ``brake_force`` (signed service-brake force, N); ``axle_forces`` (longitudinal tire
    force [rear, front], N); ``slip_velocities`` (lateral slip velocity [rear, front], m/s, positive
    along the body's left normal); ``payload_mass`` (kg). Every output is a function of time and
    state, so the plant has no direct feedthrough, except that with ``lags`` off
    ``articulation_rate``, ``traction_force``, ``brake_force``, ``axle_forces`` and
    ``slip_velocities`` follow the command at once (``state`` and ``speed`` never do).

Continuous state (:data:`HighFidelityState`)
-------------------------------------------
``[x_r, y_r, theta, gamma, speed, traction_level, brake_level, articulation_rate, slip_rear,
slip_front, distance]``: pose as in :mod:`wl_drake.model.kinematics`; ``speed`` = v; ``traction_level`` =
F_t / F_max in [-1, 1] (lagged drive force); ``brake_level`` = F_b / F_b,max in [0, 1] (lagged brake
demand); ``articulation_rate`` = omega (lagged hydraulic rate);
``slip_rear``, ``slip_front`` = q_r, q_f (lateral slip ratios vy / |vx|); ``distance`` = s (travelled
distance, m, the coordinate of the ground field). The forces are stored as levels because Drake's
error control bounds the absolute error of every state alike (1e-4 by default): in newtons that
would mean 1e-4 N and tiny steps; as levels it is ~20 N, negligible on a 20 t machine.

Equations (e(a) = [cos a, sin a], n(a) = [-sin a, cos a], sat(x, a) = min(max(x, -a), a))
------------------------------------------------------------------------------------------
Payload (carried from the pile until ``payload_until_s`` = t_u, then dumped linearly over
``dump_duration_s`` = T_d)::

    m_p(t) = m_pay * clip(1 - (t - t_u) / T_d, 0, 1)

Static axle loads (flat ground, straight vehicle; body CG and payload positions along the axis, x
measured forward from the rear axle, wheelbase L = L_r + L_f)::

    N_f = g (m_rb c_r + m_fb (L_r + c_f) + m_p (L_r + d_p)) / L,   N_r = g m - N_f,   N = N_r + N_f = g m

Hydraulic articulation (flow limit, first-order lag, end-of-stroke stop)::

    omega'  = (sat(gdot_cmd, omega_max) - omega) / tau_h
    gdot    = omega * clip((gamma_stop - sign(omega) gamma) / delta_stop, 0, 1)

(``delta_stop`` is the cylinders' end cushioning: the rate fades to zero over the last delta_stop
before the stop, so |gamma| never passes gamma_stop and no stiff contact spring is needed.)

Kinematics with lateral slip velocities vy_r (rear axle, along n(theta)) and vy_f (front axle, along
n(theta + gamma)); with vy = 0 these are exactly :func:`wl_drake.model.f_rear`::

    thetadot_k = (v sin gamma - L_f gdot) / (L_r cos gamma + L_f)                 (eq. 1, no slip)
    v_f        = v cos gamma + L_r thetadot_k sin gamma                            (front-axle speed)
    vy_r = |v| q_r,   vy_f = |v_f| q_f
    x_r' = v cos theta - vy_r sin theta,   y_r' = v sin theta + vy_r cos theta
    theta' = thetadot_k + (vy_f - vy_r cos gamma) / (L_r cos gamma + L_f),   gamma' = gdot

(the last line is the front-axle constraint pdot_f . n(theta + gamma) = vy_f, solved for theta').

Lateral tire slip, first-order relaxation (relaxation length sigma; regular at standstill because
the slip *velocity* is |vx| q, which vanishes with the speed)::

    a_y,r = v thetadot_k,   a_y,f = v_f (thetadot_k + gdot)                      (centripetal)
    F_req,i = N_i (a_y,i / g + G_i)      G_i = grad h(p_i) . n_i                  (cross-slope)
    C_i = c_alpha N_ref (N_i / N_ref)^e                                           (cornering stiffness)
    q_ss,i = -(mu N_i / C_i) artanh(sat(F_req,i / (mu N_i), 0.95))                (tire F_y = -mu N tanh(C q / mu N))
    q_i' = (q_ss,i - q_i) (|vx_i| + v_relax) / sigma

Drivetrain, brake, traction limits. The command splits into a drive part and a brake part by the
smoothed direction of motion s_v = tanh(v / v_dir)::

    B = max(0, -s_v F_cmd)                      (brake demand: the part opposing motion)
    T = F_cmd - sign(F_cmd) B                   (drive demand; all of F_cmd at rest)
    F_t' = (sat(T, F_max) - F_t) / tau_t,   F_b' = (min(B, F_b,max) - F_b) / tau_b
    F_drive = sat(F_t, min(F_max, mu N, P / max(|v|, v_eps)))                      (torque, friction, power)
    F_brake = -min(F_b, mu N) tanh(v / v_brake)
    F_x = sat(F_drive + F_brake, mu N)

Axles (4WD, no inter-axle differential: both axles turn at one wheel speed). The force splits with
the axle loads; when v_f != v (only while articulating, for L_f = L_r) the locked driveline winds
up, pushing one axle and dragging the other::

    F_w = sat_[lo, hi](c_x (N_r N_f / N) (v_f - v) / max(|v|, v_slip))           (scrub / wind-up)
    F_xr = F_x N_r / N + F_w,   F_xf = F_x N_f / N - F_w
    [lo, hi] keeps |F_xr| <= mu N_r and |F_xf| <= mu N_f (the shaft torque F_xr + F_xf = F_x holds)

Longitudinal dynamics, in the rear-axle speed v as generalised speed (virtual power of the axle
forces, lambda = dv_f/dv = (L_r + L_f cos gamma) / (L_r cos gamma + L_f), = 1 for L_f = L_r)::

    M(gamma, m_p) v' = F_xr + lambda F_xf - c_rr(s) N tanh(v / v_rr)
    s' = |v|

with M the kinetic-energy mass of both bodies and the payload at gdot = 0 (kappa = sin gamma /
(L_r cos gamma + L_f), body j's CG at c_j ahead of the joint)::

    M = m_rot + m_rb (1 + c_r^2 kappa^2) + I_rb kappa^2 + I_fb kappa^2
        + sum_j m_j (1 + kappa^2 (L_r^2 + c_j^2 + 2 L_r c_j cos gamma) - 2 kappa c_j sin gamma)

Ground (``disturbances``): c_rr(s) = c_rr0 (1 + delta(s)), delta a seeded, smooth, periodic random
field along the travelled distance (white noise smoothed by a Gaussian kernel, precomputed on a grid
and interpolated); h(p) a seeded terrain with a mean cross-fall plus a few sinusoidal undulations,
whose gradient G_i gives the cross-slope drift. Measurement noise (``measurement_noise``): seeded
Gaussian samples held over ``noise.period`` (a deterministic function of time), added to ``state``
and ``speed`` only.

Switches: ``slip`` off removes the cornering slip and the wind-up (the cross-slope drift stays with
``disturbances``); ``lags`` off makes omega, F_t, F_b follow their (limited) demands at once;
``disturbances`` off sets delta = 0 and G_i = 0. With ``slip`` and ``disturbances`` off the pose
obeys eq. (1) exactly for the plant's own v and gdot.

Not modelled: the mass-matrix coupling between v and gdot (and dM/dt), yaw-inertia lag of the
lateral dynamics, load transfer from acceleration/articulation, combined-slip friction (friction
ellipse), longitudinal grade, tire/soil deformation and sinkage, the steering's pressure limit
(the articulation is a flow-limited rate source, so the wind-up does not slow it), gears, bucket and
boom motion, roll/pitch.
"""

# No ``from __future__ import annotations``: ``yaml_load_typed`` reads the dataclass field types at
# run time (see wl_drake/scenario.py).

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from wl_drake.model import VehicleParams, rear_to_front

GRAVITY = 9.81
"""Gravitational acceleration (m/s^2)."""

HighFidelityState = namedview(
    "HighFidelityState",
    [
        "x_r",
        "y_r",
        "theta",
        "gamma",
        "speed",
        "traction_level",
        "brake_level",
        "articulation_rate",
        "slip_rear",
        "slip_front",
        "distance",
    ],
)
"""Names of the plant's continuous state (see the module docstring)."""

NUM_STATES = len(HighFidelityState.get_fields())

_SLIP_RATIO_CLIP = 0.95  # F_req / (mu N) beyond this is sliding; artanh(0.95) = 1.83 caps q_ss


# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------


@dataclass
class MassParams:
    """Masses, centres of gravity, yaw inertias and the payload of a ~20 t wheel loader.

    Class data (published data sheets of the 20-25 t class, e.g. Volvo L120-L150, CAT 950-966;
    ranges, not one machine): operating mass ~18-26 t, buckets ~3-4.5 m^3. The body split and CG positions are chosen (assumption) so that the
    empty machine has ~45 % and the loaded one ~70 % of its weight on the front axle, the usual
    balance of wheel loaders (counterweight over the rear axle, boom and bucket ahead of the front).
    """

    rear_body_mass: float = 11_000.0
    """Rear frame with engine, cab, transmission and counterweight (kg). Assumed split of a 20 t operating
    mass."""
    front_body_mass: float = 9_000.0
    """Front frame with lift arms and empty bucket (kg). Assumed split of a 20 t operating mass."""
    rear_body_cg: float = 0.0
    """Rear-body CG ahead of the rear axle (m). Assumption: engine ahead and counterweight behind balance over
    the axle."""
    front_body_cg: float = 1.6
    """Front-body CG ahead of the articulation joint (m). Assumption: at the front axle (L_f), boom and bucket
    ahead of it balance the frame behind."""
    rear_body_yaw_inertia: float = 20_000.0
    """Rear-body yaw inertia about its CG (kg m^2). Uniform box 11 t, 4.0 m x 2.6 m: m (l^2 + w^2) / 12 =
    2.1e4."""
    front_body_yaw_inertia: float = 20_000.0
    """Front-body yaw inertia about its CG (kg m^2). Uniform box 9 t, 4.5 m x 2.6 m: 2.0e4."""
    rotating_mass: float = 1_500.0
    """Translational equivalent of wheels and driveline inertia (kg). 4 wheels of ~250 kg m^2 on 0.8 m rolling
    radius: 4 * 250 / 0.8^2."""
    payload_mass: float = 6_000.0
    """Bucket payload (kg). A 3.5 m^3 bucket of gravel at ~1.7 t/m^3 (heaped)."""
    payload_offset: float = 3.3
    """Payload CG ahead of the articulation joint (m), bucket in carry position ~1.7 m ahead of the front axle
    (assumption)."""
    dump_duration_s: float = 1.0
    """Time to empty the bucket after ``payload_until_s`` (s); 0 drops the payload at once."""

    @property
    def operating_mass(self) -> float:
        """Empty operating mass (kg), 20 t."""
        return self.rear_body_mass + self.front_body_mass


@dataclass
class DrivetrainParams:
    """Engine, torque converter, transmission and service brakes.

    Class data (published data sheets of the 20-25 t class, e.g. Volvo L120-L150, CAT 950-966; ranges,
    not one machine): engines of ~190-230 kW and a first-gear tractive force (~150-200 kN) that exceeds
    the tire-ground adhesion.
    """

    max_traction_force: float = 180_000.0
    """Largest drive force at the wheels, torque-converter stall in first gear (N). Class range 150-200 kN."""
    wheel_power: float = 150_000.0
    """Power available at the wheels (W): ~200 kW engine times ~0.75 (torque converter and transmission at low
    speed, hydraulic pumps)."""
    power_speed_floor: float = 0.1
    """v_eps in |F| <= P / max(|v|, v_eps) (m/s); below P / F_max = 0.83 m/s the force limit governs anyway."""
    traction_time_constant: float = 0.5
    """tau_t: engine speed-up and torque-converter response to a force command (s). Assumption, typical 0.3-1 s
    for diesel + converter."""
    max_brake_force: float = 150_000.0
    """Largest service-brake force (N): wet multi-disc brakes on all four wheels, ~0.6 g at 26 t; friction
    limits it first."""
    brake_time_constant: float = 0.15
    """tau_b: brake-pressure build-up (s). Assumption (hydraulic brake actuation 0.1-0.2 s)."""
    direction_speed: float = 0.05
    """v_dir: speed over which the sign of motion is smoothed when splitting drive and brake (m/s)."""
    brake_speed: float = 0.1
    """v_brake: the brake force fades as tanh(v / v_brake) near standstill so it never pushes (m/s). Sets the
    stiffness F_b / (M v_brake) ~ 60 1/s."""


@dataclass
class TireParams:
    """Tire-ground contact of large earth-mover (OTR) tires on a gravel site.

    Rolling resistance and adhesion: J. Y. Wong, *Theory of Ground Vehicles*, ch. 1 (rolling
    resistance of tires on soil/gravel ~0.03-0.08; peak adhesion on dry gravel/soil ~0.6).
    """

    friction_coefficient: float = 0.6
    """mu: tire-ground adhesion (-), dry gravel / compacted soil (Wong, ch. 1)."""
    rolling_resistance: float = 0.05
    """c_rr0: rolling-resistance coefficient (-), gravel / medium-hard soil (Wong: 0.03-0.08)."""
    rolling_resistance_speed: float = 0.05
    """v_rr: rolling resistance ramps in as tanh(v / v_rr) so it vanishes at rest (m/s)."""
    cornering_coefficient: float = 4.0
    """c_alpha: cornering stiffness per unit load at N_ref (1/rad). Assumption: truck tires on roads give ~6-11
    /rad; large bias OTR tires on loose gravel less."""
    cornering_reference_load: float = 100_000.0
    """N_ref: load at which C = c_alpha N (N), about one axle of the empty machine."""
    cornering_load_exponent: float = 0.8
    """e in C = c_alpha N_ref (N / N_ref)^e (-): cornering stiffness grows less than linearly with load
    (degressive tire characteristic)."""
    relaxation_length: float = 0.5
    """sigma: lateral relaxation length (m); of the order of the tire radius (~0.8 m for 23.5R25), shorter for
    a stiff carcass."""
    relaxation_speed_floor: float = 0.1
    """v_relax in q' = (q_ss - q)(|vx| + v_relax) / sigma (m/s): keeps the lag finite (5 s) at rest."""
    longitudinal_slip_stiffness: float = 8.0
    """c_x: longitudinal force per unit load per unit slip (-). Assumption: car tires ~15-20 on roads, OTR
    tires on gravel less."""
    slip_speed_floor: float = 0.2
    """v_slip: slip = (speed difference) / max(|v|, v_slip) (m/s), regular at standstill."""


@dataclass
class SteeringParams:
    """Hydraulic articulation steering (two cylinders fed by a load-sensing pump)."""

    max_rate: float = 0.3
    """omega_max: flow-limited articulation rate (rad/s). Lock to lock (+-0.7 rad) in ~4-5 s is typical of the
    class."""
    time_constant: float = 0.2
    """tau_h: valve and pressure build-up lag of the articulation rate (s)."""
    stop_angle: float = 0.45
    """gamma_stop: mechanical articulation stop (rad), beyond VehicleParams.gamma_max = 0.40 of the planner."""
    cushion_angle: float = 0.03
    """delta_stop: end-of-stroke cushioning (rad); the rate fades linearly to zero over this angle before the
    stop."""


@dataclass
class GroundParams:
    """Seeded, repeatable ground disturbances (used when ``disturbances`` is on)."""

    rolling_resistance_variation: float = 0.2
    """Standard deviation of delta in c_rr = c_rr0 (1 + delta) (-): uneven, patchy ground."""
    rolling_resistance_correlation: float = 2.0
    """Standard deviation of the Gaussian smoothing kernel of delta along the travelled distance (m)."""
    field_spacing: float = 0.25
    """Grid spacing of the precomputed rolling-resistance field (m)."""
    field_length: float = 2000.0
    """Length of the field (m); it is periodic beyond (a loading cycle travels ~40 m)."""
    mean_cross_slope: float = 0.03
    """Magnitude of the terrain's mean gradient (-), direction drawn from the seed; site drainage cross-fall is
    typically 2-4 %."""
    slope_variation: float = 0.02
    """RMS of the terrain gradient's undulations (-)."""
    slope_modes: int = 6
    """Number of sinusoidal undulations of the terrain."""
    slope_wavelength_min: float = 10.0
    """Shortest undulation wavelength (m)."""
    slope_wavelength_max: float = 40.0
    """Longest undulation wavelength (m)."""


@dataclass
class NoiseParams:
    """Measurement noise on ``state`` and ``speed`` (used when ``measurement_noise`` is on).

    Assumed sensor grade: RTK-GNSS position, dual-antenna GNSS heading, an articulation-angle
    encoder and a drivetrain speed sensor.
    """

    position: float = 0.02
    """Standard deviation of x_r and y_r (m); RTK-GNSS ~1-2 cm."""
    heading: float = 0.005
    """Standard deviation of theta (rad); dual-antenna GNSS ~0.2-0.3 deg."""
    articulation: float = 0.002
    """Standard deviation of gamma (rad)."""
    speed: float = 0.02
    """Standard deviation of the measured speed (m/s)."""
    period: float = 0.01
    """A new sample every ``period`` (s), held in between; independent at controller instants that are
    multiples of it."""
    horizon: float = 600.0
    """Length of the precomputed noise table (s); the sequence repeats beyond it."""


@dataclass
class HighFidelityParams:
    """Every parameter of :class:`HighFidelityWheelLoader`; geometry and planner limits come from
    ``VehicleParams``."""

    mass: MassParams = field(default_factory=MassParams)
    """Masses, inertias, payload."""
    drivetrain: DrivetrainParams = field(default_factory=DrivetrainParams)
    """Traction and braking."""
    tire: TireParams = field(default_factory=TireParams)
    """Tire-ground contact."""
    steering: SteeringParams = field(default_factory=SteeringParams)
    """Hydraulic articulation."""
    ground: GroundParams = field(default_factory=GroundParams)
    """Ground disturbances."""
    noise: NoiseParams = field(default_factory=NoiseParams)
    """Measurement noise."""
    slip: bool = True
    """Tire slip: cornering slip at both axles and the driveline wind-up."""
    lags: bool = True
    """Drivetrain, brake and articulation lags (off: the limited demands act at once)."""
    disturbances: bool = True
    """Rolling-resistance field and cross-slope drift."""
    measurement_noise: bool = False
    """Noise on the ``state`` and ``speed`` outputs."""
    seed: int = 0
    """Seed of the ground fields and the measurement noise (non-negative)."""

    def validate(self, vehicle: VehicleParams) -> None:
        """Raise ``ValueError`` naming the first invalid field."""
        positive = {
            "mass.rear_body_mass": self.mass.rear_body_mass,
            "mass.front_body_mass": self.mass.front_body_mass,
            "drivetrain.max_traction_force": self.drivetrain.max_traction_force,
            "drivetrain.wheel_power": self.drivetrain.wheel_power,
            "drivetrain.power_speed_floor": self.drivetrain.power_speed_floor,
            "drivetrain.traction_time_constant": self.drivetrain.traction_time_constant,
            "drivetrain.max_brake_force": self.drivetrain.max_brake_force,
            "drivetrain.brake_time_constant": self.drivetrain.brake_time_constant,
            "drivetrain.direction_speed": self.drivetrain.direction_speed,
            "drivetrain.brake_speed": self.drivetrain.brake_speed,
            "tire.friction_coefficient": self.tire.friction_coefficient,
            "tire.rolling_resistance_speed": self.tire.rolling_resistance_speed,
            "tire.cornering_coefficient": self.tire.cornering_coefficient,
            "tire.cornering_reference_load": self.tire.cornering_reference_load,
            "tire.relaxation_length": self.tire.relaxation_length,
            "tire.relaxation_speed_floor": self.tire.relaxation_speed_floor,
            "tire.slip_speed_floor": self.tire.slip_speed_floor,
            "steering.max_rate": self.steering.max_rate,
            "steering.time_constant": self.steering.time_constant,
            "steering.stop_angle": self.steering.stop_angle,
            "steering.cushion_angle": self.steering.cushion_angle,
            "ground.field_spacing": self.ground.field_spacing,
            "ground.field_length": self.ground.field_length,
            "ground.slope_wavelength_min": self.ground.slope_wavelength_min,
            "noise.period": self.noise.period,
            "noise.horizon": self.noise.horizon,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"HighFidelityParams.{name}: must be positive and finite, got {value}")
        non_negative = {
            "mass.payload_mass": self.mass.payload_mass,
            "mass.rotating_mass": self.mass.rotating_mass,
            "mass.rear_body_yaw_inertia": self.mass.rear_body_yaw_inertia,
            "mass.front_body_yaw_inertia": self.mass.front_body_yaw_inertia,
            "mass.dump_duration_s": self.mass.dump_duration_s,
            "tire.rolling_resistance": self.tire.rolling_resistance,
            "tire.longitudinal_slip_stiffness": self.tire.longitudinal_slip_stiffness,
            "ground.rolling_resistance_variation": self.ground.rolling_resistance_variation,
            "ground.rolling_resistance_correlation": self.ground.rolling_resistance_correlation,
            "ground.mean_cross_slope": self.ground.mean_cross_slope,
            "ground.slope_variation": self.ground.slope_variation,
            "noise.position": self.noise.position,
            "noise.heading": self.noise.heading,
            "noise.articulation": self.noise.articulation,
            "noise.speed": self.noise.speed,
        }
        for name, value in non_negative.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"HighFidelityParams.{name}: must be non-negative and finite, got {value}")
        if self.ground.slope_wavelength_max < self.ground.slope_wavelength_min:
            raise ValueError("HighFidelityParams.ground.slope_wavelength_max: must be >= slope_wavelength_min")
        if self.ground.slope_modes < 0:
            raise ValueError("HighFidelityParams.ground.slope_modes: must be non-negative")
        if self.seed < 0:
            raise ValueError(f"HighFidelityParams.seed: must be non-negative, got {self.seed}")
        loads = axle_loads(self.mass, vehicle, payload_mass=self.mass.payload_mass)
        if min(loads) <= 0.0 or min(axle_loads(self.mass, vehicle, payload_mass=0.0)) <= 0.0:
            raise ValueError("HighFidelityParams.mass: an axle load is not positive (the machine would tip)")


def axle_loads(mass: MassParams, vehicle: VehicleParams, *, payload_mass: float) -> tuple[float, float]:
    """Static normal loads ``(N_r, N_f)`` (N) on flat ground, straight vehicle, with ``payload_mass`` kg on
    board."""
    wheelbase = vehicle.L_r + vehicle.L_f
    moment = (
        mass.rear_body_mass * mass.rear_body_cg
        + mass.front_body_mass * (vehicle.L_r + mass.front_body_cg)
        + payload_mass * (vehicle.L_r + mass.payload_offset)
    )
    front = GRAVITY * moment / wheelbase
    total = GRAVITY * (mass.operating_mass + payload_mass)
    return total - front, front


def effective_mass(gamma: float, payload_mass: float, mass: MassParams, vehicle: VehicleParams) -> float:
    """Kinetic-energy mass M(gamma, m_p) of the longitudinal equation (kg), see the module docstring."""
    L_r, L_f = vehicle.L_r, vehicle.L_f
    sg, cg = math.sin(gamma), math.cos(gamma)
    kappa = sg / (L_r * cg + L_f)
    k2 = kappa * kappa

    def front_item(m, c):
        return m * (1.0 + k2 * (L_r * L_r + c * c + 2.0 * L_r * c * cg) - 2.0 * kappa * c * sg)

    return (
        mass.rotating_mass
        + mass.rear_body_mass * (1.0 + mass.rear_body_cg**2 * k2)
        + (mass.rear_body_yaw_inertia + mass.front_body_yaw_inertia) * k2
        + front_item(mass.front_body_mass, mass.front_body_cg)
        + front_item(payload_mass, mass.payload_offset)
    )


# ---------------------------------------------------------------------------
# Seeded ground fields and noise
# ---------------------------------------------------------------------------


class _GroundField:
    """Rolling-resistance field delta(s) on a periodic grid and a sinusoidal terrain gradient."""

    def __init__(self, ground: GroundParams, seed: int):
        rng = np.random.default_rng([seed, 1])
        n = max(int(round(ground.field_length / ground.field_spacing)), 8)
        white = rng.standard_normal(n)
        width = ground.rolling_resistance_correlation / ground.field_spacing
        if width > 0.0:
            lag = np.minimum(np.arange(n), n - np.arange(n)).astype(float)
            kernel = np.exp(-0.5 * (lag / width) ** 2)
            kernel /= math.sqrt(float(np.sum(kernel**2)))  # unit variance of the smoothed field
            smooth = np.real(np.fft.ifft(np.fft.fft(white) * np.fft.fft(kernel)))  # circular: periodic field
        else:
            smooth = white
        self.spacing = ground.field_spacing
        self.values = (ground.rolling_resistance_variation * smooth).tolist()
        self.n = n

        rng = np.random.default_rng([seed, 2])
        direction = rng.uniform(0.0, 2.0 * math.pi)
        self.mean_gradient = (
            ground.mean_cross_slope * math.cos(direction),
            ground.mean_cross_slope * math.sin(direction),
        )
        modes = []
        if ground.slope_modes > 0:
            amplitude = ground.slope_variation * math.sqrt(2.0 / ground.slope_modes)  # gradient RMS = variation
            for _ in range(ground.slope_modes):
                angle = rng.uniform(0.0, 2.0 * math.pi)
                wavelength = rng.uniform(ground.slope_wavelength_min, ground.slope_wavelength_max)
                phase = rng.uniform(0.0, 2.0 * math.pi)
                wavenumber = 2.0 * math.pi / wavelength
                modes.append(
                    (wavenumber * math.cos(angle), wavenumber * math.sin(angle), phase,
                     amplitude * math.cos(angle), amplitude * math.sin(angle))
                )
        self.modes = modes

    def delta(self, s: float) -> float:
        """Relative rolling-resistance variation at travelled distance ``s`` (linear interpolation)."""
        u = s / self.spacing
        i = math.floor(u)
        w = u - i
        i %= self.n
        return (1.0 - w) * self.values[i] + w * self.values[(i + 1) % self.n]

    def gradient(self, x: float, y: float) -> tuple[float, float]:
        """Terrain gradient grad h at the world point (x, y) (-)."""
        gx, gy = self.mean_gradient
        for kx, ky, phase, ax, ay in self.modes:
            c = math.cos(kx * x + ky * y + phase)
            gx += ax * c
            gy += ay * c
        return gx, gy


def _noise_table(noise: NoiseParams, seed: int) -> np.ndarray:
    """(K, 5) noise samples for [x_r, y_r, theta, gamma, speed]."""
    rng = np.random.default_rng([seed, 3])
    count = max(int(math.ceil(noise.horizon / noise.period)), 1)
    sigma = np.array([noise.position, noise.position, noise.heading, noise.articulation, noise.speed])
    return rng.standard_normal((count, 5)) * sigma


def _clip(x: float, limit: float) -> float:
    return -limit if x < -limit else (limit if x > limit else x)


# ---------------------------------------------------------------------------
# The system
# ---------------------------------------------------------------------------


class HighFidelityWheelLoader(LeafSystem):
    """High-fidelity articulated wheel loader (the paper's AGX Dynamics stand-in); see the module docstring.

    Input ports ``traction_cmd`` (N) and ``articulation_rate_cmd`` (rad/s); output ports ``state``,
    ``speed``, ``front_state`` (measured), ``true_state``, ``true_speed``, ``articulation_rate``,
    ``traction_force``, ``brake_force``, ``axle_forces``, ``slip_velocities``, ``payload_mass``.
    """

    def __init__(
        self,
        *,
        vehicle: VehicleParams | None = None,
        params: HighFidelityParams | None = None,
        payload_until_s: float = 0.0,
        initial_state=(0.0, 0.0, 0.0, 0.0),
        initial_speed: float = 0.0,
    ):
        super().__init__()
        self.vehicle = vehicle or VehicleParams()
        self.params = params or HighFidelityParams()
        self.params.validate(self.vehicle)
        if not math.isfinite(payload_until_s):
            raise ValueError(f"payload_until_s: must be finite, got {payload_until_s}")
        self.payload_until_s = float(payload_until_s)
        p = self.params

        self._N_r0, self._N_f0 = axle_loads(p.mass, self.vehicle, payload_mass=0.0)
        N_r1, N_f1 = axle_loads(p.mass, self.vehicle, payload_mass=p.mass.payload_mass)
        self._dN_r, self._dN_f = N_r1 - self._N_r0, N_f1 - self._N_f0
        self._ground = _GroundField(p.ground, p.seed)
        self._noise = _noise_table(p.noise, p.seed) if p.measurement_noise else None

        x0 = np.zeros(NUM_STATES)
        x0[:4] = np.asarray(initial_state, dtype=float)
        x0[4] = float(initial_speed)
        self.DeclareContinuousState(BasicVector(x0))

        self._traction_cmd_port = self.DeclareVectorInputPort("traction_cmd", 1)
        self._rate_cmd_port = self.DeclareVectorInputPort("articulation_rate_cmd", 1)

        state_only = {self.time_ticket(), self.xc_ticket()}
        # With the lags off, the forces and the rate follow the command at once: direct feedthrough.
        actuated = state_only if p.lags else {self.all_sources_ticket()}
        self.DeclareVectorOutputPort("state", 4, self._calc_state, prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("speed", 1, self._calc_speed, prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("front_state", 4, self._calc_front_state, prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("true_state", 4, self._calc_true_state, prerequisites_of_calc={self.xc_ticket()})
        self.DeclareVectorOutputPort("true_speed", 1, self._calc_true_speed, prerequisites_of_calc={self.xc_ticket()})
        self.DeclareVectorOutputPort(
            "articulation_rate", 1, self._output_calc("articulation_rate"), prerequisites_of_calc=actuated
        )
        self.DeclareVectorOutputPort(
            "traction_force", 1, self._output_calc("traction_force"), prerequisites_of_calc=actuated
        )
        self.DeclareVectorOutputPort("brake_force", 1, self._output_calc("brake_force"), prerequisites_of_calc=actuated)
        self.DeclareVectorOutputPort("axle_forces", 2, self._output_calc("axle_forces"), prerequisites_of_calc=actuated)
        self.DeclareVectorOutputPort(
            "slip_velocities", 2, self._output_calc("slip_velocities"), prerequisites_of_calc=actuated
        )
        self.DeclareVectorOutputPort("payload_mass", 1, self._calc_payload, prerequisites_of_calc={self.time_ticket()})

    # -- public helpers -------------------------------------------------------

    def set_initial_state(self, context, x, v: float = 0.0, gdot: float = 0.0) -> None:
        """Set pose ``x`` = [x_r, y_r, theta, gamma], speed ``v`` and articulation rate in this plant's ``context``.

        The lag states start at rest (no traction or brake force, articulation rate ``gdot``), the
        slip ratios and the travelled distance at zero.
        """
        full = np.zeros(NUM_STATES)
        full[:4] = np.asarray(x, dtype=float)
        full[4] = float(v)
        full[7] = float(gdot)
        context.SetContinuousState(full)

    def payload_on_board(self, t: float) -> float:
        """Payload mass at time ``t`` (kg)."""
        return self.params.mass.payload_mass * self._payload_fraction(t)

    def normal_loads(self, t: float) -> tuple[float, float]:
        """Axle loads ``(N_r, N_f)`` at time ``t`` (N)."""
        frac = self._payload_fraction(t)
        return self._N_r0 + frac * self._dN_r, self._N_f0 + frac * self._dN_f

    def traction_limit(self, t: float, v: float) -> float:
        """Largest drive force at time ``t`` and speed ``v`` (N): min(F_max, mu N, P / max(|v|, v_eps))."""
        d = self.params.drivetrain
        N_r, N_f = self.normal_loads(t)
        return min(
            d.max_traction_force,
            self.params.tire.friction_coefficient * (N_r + N_f),
            d.wheel_power / max(abs(v), d.power_speed_floor),
        )

    # -- dynamics -------------------------------------------------------------

    def _payload_fraction(self, t: float) -> float:
        late = t - self.payload_until_s
        if late <= 0.0:
            return 1.0
        dump = self.params.mass.dump_duration_s
        if dump <= 0.0 or late >= dump:
            return 0.0
        return 1.0 - late / dump

    def _evaluate(self, t: float, xs, command):
        """Derivatives and signals at time ``t``, state list ``xs``, ``command`` = (F_cmd, gdot_cmd) or None.

        ``command`` may be None only when ``lags`` is on and the derivatives of the lag states are
        not wanted (output ports that read state only).
        """
        p = self.params
        veh = self.vehicle
        tire = p.tire
        drive = p.drivetrain
        steer = p.steering
        x_r, y_r, theta, gamma, v, F_t, F_b, omega, q_r, q_f, distance = xs
        F_t *= drive.max_traction_force  # levels -> N
        F_b *= drive.max_brake_force

        frac = self._payload_fraction(t)
        N_r = self._N_r0 + frac * self._dN_r
        N_f = self._N_f0 + frac * self._dN_f
        N = N_r + N_f
        mu = tire.friction_coefficient

        # Demands from the command (drive / brake split by the direction of motion).
        if command is not None:
            F_cmd, rate_cmd = command
            s_v = math.tanh(v / drive.direction_speed)
            brake_demand = max(0.0, -s_v * F_cmd)
            drive_demand = F_cmd - math.copysign(brake_demand, F_cmd)
            drive_demand = _clip(drive_demand, drive.max_traction_force)
            brake_demand = min(brake_demand, drive.max_brake_force)
            rate_demand = _clip(rate_cmd, steer.max_rate)
            if not p.lags:
                F_t, F_b, omega = drive_demand, brake_demand, rate_demand

        # Articulation with the end-of-stroke stop.
        if omega > 0.0:
            room = (steer.stop_angle - gamma) / steer.cushion_angle
        else:
            room = (steer.stop_angle + gamma) / steer.cushion_angle
        gdot = omega * (0.0 if room < 0.0 else (1.0 if room > 1.0 else room))

        # Kinematics (eq. 1) plus the lateral slip velocities.
        L_r, L_f = veh.L_r, veh.L_f
        sg, cg = math.sin(gamma), math.cos(gamma)
        den = L_r * cg + L_f
        thetadot_k = (v * sg - L_f * gdot) / den
        v_f = v * cg + L_r * thetadot_k * sg
        v_abs, v_f_abs = abs(v), abs(v_f)
        vy_r = v_abs * q_r
        vy_f = v_f_abs * q_f
        thetadot = thetadot_k + (vy_f - vy_r * cg) / den
        st, ct = math.sin(theta), math.cos(theta)
        xdot = v * ct - vy_r * st
        ydot = v * st + vy_r * ct

        # Longitudinal forces.
        traction_limit = min(drive.max_traction_force, mu * N, drive.wheel_power / max(v_abs, drive.power_speed_floor))
        F_drive = _clip(F_t, traction_limit)
        F_brake = -min(F_b, mu * N) * math.tanh(v / drive.brake_speed)
        F_x = _clip(F_drive + F_brake, mu * N)
        F_r0 = F_x * N_r / N
        F_f0 = F_x * N_f / N
        if p.slip:
            stiffness = tire.longitudinal_slip_stiffness * N_r * N_f / N / max(v_abs, tire.slip_speed_floor)
            F_w = stiffness * (v_f - v)
            lo = max(-mu * N_r - F_r0, F_f0 - mu * N_f)
            hi = min(mu * N_r - F_r0, F_f0 + mu * N_f)
            F_w = lo if F_w < lo else (hi if F_w > hi else F_w)
        else:
            F_w = 0.0
        F_xr = F_r0 + F_w
        F_xf = F_f0 - F_w
        lam = (L_r + L_f * cg) / den
        c_rr = tire.rolling_resistance
        if p.disturbances:
            c_rr = max(0.0, c_rr * (1.0 + self._ground.delta(distance)))
        F_roll = -c_rr * N * math.tanh(v / tire.rolling_resistance_speed)
        M = effective_mass(gamma, frac * p.mass.payload_mass, p.mass, veh)
        vdot = (F_xr + lam * F_xf + F_roll) / M

        signals = {
            "articulation_rate": (gdot,),
            "traction_force": (F_drive,),
            "brake_force": (F_brake,),
            "axle_forces": (F_xr, F_xf),
            "slip_velocities": (vy_r, vy_f),
        }
        if command is None:
            return None, signals

        # Lateral slip: steady state from the centripetal and cross-slope force demand, relaxed.
        F_req_r = F_req_f = 0.0
        if p.slip:
            F_req_r += N_r / GRAVITY * v * thetadot_k
            F_req_f += N_f / GRAVITY * v_f * (thetadot_k + gdot)
        if p.disturbances:
            gx, gy = self._ground.gradient(x_r, y_r)
            F_req_r += N_r * (-gx * st + gy * ct)
            phi = theta + gamma
            sp, cp = math.sin(phi), math.cos(phi)
            x_f = x_r + L_r * ct + L_f * cp
            y_f = y_r + L_r * st + L_f * sp
            gx, gy = self._ground.gradient(x_f, y_f)
            F_req_f += N_f * (-gx * sp + gy * cp)
        qdot_r = self._slip_rate(q_r, F_req_r, N_r, v_abs)
        qdot_f = self._slip_rate(q_f, F_req_f, N_f, v_f_abs)

        if p.lags:
            F_t_dot = (drive_demand - F_t) / (drive.traction_time_constant * drive.max_traction_force)
            F_b_dot = (brake_demand - F_b) / (drive.brake_time_constant * drive.max_brake_force)
            omega_dot = (rate_demand - omega) / steer.time_constant
        else:
            F_t_dot = F_b_dot = omega_dot = 0.0

        derivatives = (xdot, ydot, thetadot, gdot, vdot, F_t_dot, F_b_dot, omega_dot, qdot_r, qdot_f, v_abs)
        return derivatives, signals

    def _slip_rate(self, q: float, F_req: float, N_i: float, speed_abs: float) -> float:
        tire = self.params.tire
        capacity = tire.friction_coefficient * N_i
        C = tire.cornering_coefficient * tire.cornering_reference_load * (
            N_i / tire.cornering_reference_load
        ) ** tire.cornering_load_exponent
        ratio = _clip(F_req / capacity, _SLIP_RATIO_CLIP)
        q_ss = -(capacity / C) * math.atanh(ratio)
        return (q_ss - q) * (speed_abs + tire.relaxation_speed_floor) / tire.relaxation_length

    def _command(self, context):
        return (float(self._traction_cmd_port.Eval(context)[0]), float(self._rate_cmd_port.Eval(context)[0]))

    def DoCalcTimeDerivatives(self, context, derivatives):
        xs = context.get_continuous_state_vector().CopyToVector().tolist()
        values, _ = self._evaluate(context.get_time(), xs, self._command(context))
        derivatives.get_mutable_vector().SetFromVector(values)

    # -- outputs --------------------------------------------------------------

    def _output_calc(self, name: str):
        def calc(context, output):
            xs = context.get_continuous_state_vector().CopyToVector().tolist()
            command = None if self.params.lags else self._command(context)
            _, signals = self._evaluate(context.get_time(), xs, command)
            output.SetFromVector(signals[name])

        return calc

    def _noise_sample(self, t: float) -> np.ndarray | None:
        if self._noise is None:
            return None
        # floor(t / period) with a guard so that t = k * period (controller instants) maps to k.
        k = int(math.floor(t / self.params.noise.period + 1e-9))
        return self._noise[k % len(self._noise)]

    def _measured(self, context) -> np.ndarray:
        x = context.get_continuous_state_vector().CopyToVector()[:5]
        noise = self._noise_sample(context.get_time())
        return x if noise is None else x + noise

    def _calc_state(self, context, output):
        output.SetFromVector(self._measured(context)[:4])

    def _calc_speed(self, context, output):
        output.SetFromVector(self._measured(context)[4:5])

    def _calc_front_state(self, context, output):
        output.SetFromVector(rear_to_front(self._measured(context)[:4], self.vehicle))

    def _calc_true_state(self, context, output):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[:4])

    def _calc_true_speed(self, context, output):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[4:5])

    def _calc_payload(self, context, output):
        output.SetFromVector([self.payload_on_board(context.get_time())])


def make_highfidelity_plant(
    vehicle: VehicleParams,
    params: HighFidelityParams | None = None,
    *,
    payload_until_s: float,
    seed: int = 0,
) -> HighFidelityWheelLoader:
    """The high-fidelity plant named "plant"; ``seed`` replaces ``params.seed``.

    ``payload_until_s``: the payload is on board until this time (the cycle builder passes N Ts,
    the end of the pile -> truck half), then dumped over ``params.mass.dump_duration_s``.
    """
    params = dataclasses.replace(params or HighFidelityParams(), seed=seed)
    plant = HighFidelityWheelLoader(vehicle=vehicle, params=params, payload_until_s=payload_until_s)
    plant.set_name("plant")
    return plant


# ---------------------------------------------------------------------------
# Open-loop experiments (step responses, simulation-speed benchmark)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class OpenLoopRun:
    """Logged signals of an open-loop run of the plant (rows: log instants)."""

    time: np.ndarray
    """Log instants (s), shape (K,)."""
    command: np.ndarray
    """Commands [traction_cmd, articulation_rate_cmd] applied, (K, 2)."""
    true_state: np.ndarray
    """True pose [x_r, y_r, theta, gamma], (K, 4)."""
    state: np.ndarray
    """Measured pose, (K, 4)."""
    true_speed: np.ndarray
    """True rear-axle speed (m/s), (K,)."""
    speed: np.ndarray
    """Measured speed (m/s), (K,)."""
    articulation_rate: np.ndarray
    """Actual articulation rate (rad/s), (K,)."""
    traction_force: np.ndarray
    """Drive force after its limits (N), (K,)."""
    brake_force: np.ndarray
    """Service-brake force (N), (K,)."""
    slip_velocities: np.ndarray
    """Lateral slip velocities [rear, front] (m/s), (K, 2)."""
    payload_mass: np.ndarray
    """Payload on board (kg), (K,)."""
    wall_time_s: float
    """Wall time of ``Simulator.AdvanceTo`` alone (s)."""
    simulated_s: float
    """Simulated duration (s)."""
    integrator_steps: int
    """Steps taken by the error-controlled integrator."""
    step_shrinkages: int
    """Steps shrunk because the error estimate was too large."""
    derivative_evaluations: int
    """Evaluations of the plant's time derivatives (the cost driver)."""


def simulate_open_loop(
    vehicle: VehicleParams,
    params: HighFidelityParams | None,
    *,
    times,
    commands,
    duration: float,
    payload_until_s: float,
    seed: int = 0,
    initial_state=(0.0, 0.0, 0.0, 0.0),
    initial_speed: float = 0.0,
    command_period: float | None = None,
    log_period: float = 0.02,
) -> OpenLoopRun:
    """Run the plant on piecewise-constant commands ``commands[i]`` = [F, gdot] from ``times[i]``.

    ``command_period``: when given, the commands reach the plant through a zero-order hold of that
    period, as from a tracker running at 1 / period Hz (the integrator then steps on its updates).
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import (
        Demultiplexer,
        LogVectorOutput,
        TrajectorySource,
        ZeroOrderHold,
    )
    from pydrake.trajectories import PiecewisePolynomial

    times = np.asarray(times, dtype=float)
    commands = np.asarray(commands, dtype=float).reshape(len(times), 2)
    if times[-1] < duration:
        times = np.append(times, duration + 1.0)
        commands = np.vstack([commands, commands[-1]])
    builder = DiagramBuilder()
    plant = builder.AddSystem(make_highfidelity_plant(vehicle, params, payload_until_s=payload_until_s, seed=seed))
    source = builder.AddNamedSystem("commands", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, commands.T)))
    command_port = source.get_output_port()
    if command_period is not None:
        hold = builder.AddNamedSystem("command_hold", ZeroOrderHold(command_period, 2))
        builder.Connect(command_port, hold.get_input_port())
        command_port = hold.get_output_port()
    demux = builder.AddNamedSystem("command_demux", Demultiplexer(2))
    builder.Connect(command_port, demux.get_input_port())
    builder.Connect(demux.get_output_port(0), plant.GetInputPort("traction_cmd"))
    builder.Connect(demux.get_output_port(1), plant.GetInputPort("articulation_rate_cmd"))
    names = [
        "true_state",
        "state",
        "true_speed",
        "speed",
        "articulation_rate",
        "traction_force",
        "brake_force",
        "slip_velocities",
        "payload_mass",
    ]
    loggers = {name: LogVectorOutput(plant.GetOutputPort(name), builder, log_period) for name in names}
    command_logger = LogVectorOutput(command_port, builder, log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(context), initial_state, initial_speed)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    integrator = simulator.get_integrator()

    def data(name):
        return loggers[name].FindLog(context).data().T

    log_time = loggers["true_state"].FindLog(context).sample_times()
    return OpenLoopRun(
        time=log_time,
        command=command_logger.FindLog(context).data().T,
        true_state=data("true_state"),
        state=data("state"),
        true_speed=data("true_speed")[:, 0],
        speed=data("speed")[:, 0],
        articulation_rate=data("articulation_rate")[:, 0],
        traction_force=data("traction_force")[:, 0],
        brake_force=data("brake_force")[:, 0],
        slip_velocities=data("slip_velocities"),
        payload_mass=data("payload_mass")[:, 0],
        wall_time_s=wall,
        simulated_s=duration,
        integrator_steps=integrator.get_num_steps_taken(),
        step_shrinkages=integrator.get_num_step_shrinkages_from_error_control(),
        derivative_evaluations=integrator.get_num_derivative_evaluations(),
    )


def benchmark_commands(duration: float = 40.0, period: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """A loading-cycle-like open-loop command sequence on a ``period`` grid: ``(times, commands)``.

    Four legs (reverse, forward, reverse, forward), each: drive 30 % of the leg, hold 40 %, brake
    20 %, rest 10 % (five stops counting the start); the articulation rate is one sine period per
    leg while moving (+-0.1 rad/s, so |gamma| stays below ~0.3 rad).
    """
    times = np.arange(0.0, duration, period)
    leg = duration / 4.0
    commands = np.zeros((len(times), 2))
    for i, t in enumerate(times):
        k = min(int(t // leg), 3)
        direction = -1.0 if k % 2 == 0 else 1.0
        phase = (t - k * leg) / leg
        if phase < 0.3:
            force = 25_000.0
        elif phase < 0.7:
            force = 12_000.0
        elif phase < 0.9:
            force = -30_000.0
        else:
            force = 0.0
        commands[i, 0] = direction * force
        commands[i, 1] = 0.1 * math.sin(2.0 * math.pi * phase / 0.9) if phase < 0.9 else 0.0
    return times, commands


TRACTION_STEP = ((0.0, 0.0), (0.5, 20_000.0), (5.5, -30_000.0), (9.5, 0.0))
"""(time s, traction_cmd N) of the traction step: drive, then a command opposing the motion (brakes
to a stop, then drives in reverse), then zero (rolling resistance stops the machine)."""

ARTICULATION_STEP = ((0.0, 0.0), (0.5, 0.4), (2.5, 0.0), (3.5, -0.2), (6.0, 0.0))
"""(time s, articulation_rate_cmd rad/s) of the articulation step at standstill: above the flow
limit (runs into the stop), then below it."""


def step_responses(vehicle: VehicleParams, params: HighFidelityParams | None = None) -> dict[str, OpenLoopRun]:
    """Open-loop step responses: ``traction_empty``, ``traction_loaded`` (:data:`TRACTION_STEP`)
    and ``articulation`` (:data:`ARTICULATION_STEP`, empty, at rest)."""
    traction_times = [t for t, _ in TRACTION_STEP]
    traction = [[f, 0.0] for _, f in TRACTION_STEP]
    runs = {
        name: simulate_open_loop(
            vehicle, params, times=traction_times, commands=traction, duration=14.0,
            payload_until_s=until, log_period=0.01,
        )
        for name, until in (("traction_empty", -1e3), ("traction_loaded", 1e3))
    }
    runs["articulation"] = simulate_open_loop(
        vehicle,
        params,
        times=[t for t, _ in ARTICULATION_STEP],
        commands=[[0.0, r] for _, r in ARTICULATION_STEP],
        duration=8.0,
        payload_until_s=-1e3,
        log_period=0.01,
    )
    return runs
