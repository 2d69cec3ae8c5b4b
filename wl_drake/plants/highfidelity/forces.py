r"""The force laws of the high-fidelity plant, pure functions of floats: its actuators and its tyres.

The actuators' demands, lags and limits (the hydraulic articulation, eq. (H3); the drivetrain and
the brakes, eq. (H6)), the axle forces with the driveline's wind-up (H7), the grade force (H8) and
the tyres' lateral slip (H5). The equations, numbered, are in the docstring of
:mod:`wl_drake.plants.highfidelity.physics`, whose :func:`~wl_drake.plants.highfidelity.physics.evaluate`
combines these into the state derivative; the multibody plant's actuators
(:mod:`wl_drake.plants.multibody.actuators`) reuse the demands and limits.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from wl_drake.model import VehicleParams
from wl_drake.plants.highfidelity.disturbances import GroundField
from wl_drake.plants.highfidelity.params import (
    GRAVITY,
    DrivetrainParams,
    HighFidelityParams,
    SteeringParams,
    TireParams,
)

_SLIP_RATIO_CLIP = 0.95  # F_req / (mu N) beyond this is sliding; artanh(0.95) = 1.83 caps q_ss


def _clip(x: float, limit: float) -> float:
    return -limit if x < -limit else (limit if x > limit else x)


class Actuators(NamedTuple):
    """What the drivetrain, the brakes and the steering deliver (or are asked for), eq. (H3), (H6)."""

    traction_force: float
    """F_t (N), before the traction limits."""
    brake_force: float
    """F_b >= 0 (N), before the friction limit."""
    articulation_rate: float
    """omega (rad/s), before the end-of-stroke cushioning."""


def traction_limit(v: float, normal_load: float, drivetrain: DrivetrainParams, tire: TireParams) -> float:
    """Largest drive force min(F_max, mu N, P / max(|v|, v_eps)) of eq. (H6) (N) at speed ``v``, load N."""
    return min(
        drivetrain.max_traction_force,
        tire.friction_coefficient * normal_load,
        drivetrain.wheel_power / max(abs(v), drivetrain.power_speed_floor),
    )


def demands(
    v: float, traction_cmd: float, rate_cmd: float, drivetrain: DrivetrainParams, steering: SteeringParams
) -> Actuators:
    """Limited demands sat(T, F_max), min(B, F_b,max), sat(gdot_cmd, omega_max) of eq. (H3), (H6)."""
    s_v = math.tanh(v / drivetrain.direction_speed)
    brake = max(0.0, -s_v * traction_cmd)
    drive = traction_cmd - math.copysign(brake, traction_cmd)
    return Actuators(
        _clip(drive, drivetrain.max_traction_force),
        min(brake, drivetrain.max_brake_force),
        _clip(rate_cmd, steering.max_rate),
    )


def lag_rates(
    actual: Actuators, demand: Actuators, drivetrain: DrivetrainParams, steering: SteeringParams
) -> tuple[float, float, float]:
    """Time derivatives of ``traction_level``, ``brake_level`` (1/s) and omega (rad/s^2), eq. (H3), (H6)."""
    return (
        (demand.traction_force - actual.traction_force)
        / (drivetrain.traction_time_constant * drivetrain.max_traction_force),
        (demand.brake_force - actual.brake_force) / (drivetrain.brake_time_constant * drivetrain.max_brake_force),
        (demand.articulation_rate - actual.articulation_rate) / steering.time_constant,
    )


def stroke_limited_rate(omega: float, gamma: float, steering: SteeringParams) -> float:
    """Articulation rate gdot of eq. (H3): omega faded to zero over the last cushion angle before the stop."""
    if omega > 0.0:
        room = (steering.stop_angle - gamma) / steering.cushion_angle
    else:
        room = (steering.stop_angle + gamma) / steering.cushion_angle
    return omega * (0.0 if room < 0.0 else (1.0 if room > 1.0 else room))


def slip_rate(q: float, F_req: float, N_i: float, speed_abs: float, tire: TireParams) -> float:
    """q_i' of eq. (H5) for one axle: slip ratio ``q``, lateral force demand ``F_req`` (N), load ``N_i``."""
    capacity = tire.friction_coefficient * N_i
    C = (
        tire.cornering_coefficient
        * tire.cornering_reference_load
        * (N_i / tire.cornering_reference_load) ** tire.cornering_load_exponent
    )
    ratio = _clip(F_req / capacity, _SLIP_RATIO_CLIP)
    q_ss = -(capacity / C) * math.atanh(ratio)
    return (q_ss - q) * (speed_abs + tire.relaxation_speed_floor) / tire.relaxation_length


def axle_forces(
    actuators: Actuators, v: float, v_f: float, N_r: float, N_f: float, params: HighFidelityParams
) -> tuple[float, float, float, float]:
    """(F_drive, F_brake, F_xr, F_xf) of eq. (H6), (H7) (N)."""
    tire, drive = params.tire, params.drivetrain
    N = N_r + N_f
    mu = tire.friction_coefficient
    F_drive = _clip(actuators.traction_force, traction_limit(v, N, drive, tire))
    F_brake = -min(actuators.brake_force, mu * N) * math.tanh(v / drive.brake_speed)
    F_x = _clip(F_drive + F_brake, mu * N)
    F_r0 = F_x * N_r / N
    F_f0 = F_x * N_f / N
    F_w = 0.0
    if params.slip:
        stiffness = tire.longitudinal_slip_stiffness * N_r * N_f / N / max(abs(v), tire.slip_speed_floor)
        F_w = stiffness * (v_f - v)
        lo = max(-mu * N_r - F_r0, F_f0 - mu * N_f)
        hi = min(mu * N_r - F_r0, F_f0 + mu * N_f)
        F_w = lo if F_w < lo else (hi if F_w > hi else F_w)
    return F_drive, F_brake, F_r0 + F_w, F_f0 - F_w


def grade_force(ground: GroundField, theta: float, gamma: float, lam: float, N_r: float, N_f: float) -> float:
    """F_g of eq. (H8) (N): the site slope's grade resistance along the machine."""
    s_x, s_y = ground.site_slope
    phi = theta + gamma
    rear = s_x * math.cos(theta) + s_y * math.sin(theta)
    front = s_x * math.cos(phi) + s_y * math.sin(phi)
    return -(N_r * rear + lam * N_f * front)


def lateral_force_demands(
    rear_pose: tuple[float, float, float, float],
    v: float,
    v_f: float,
    thetadot_k: float,
    gdot: float,
    N_r: float,
    N_f: float,
    params: HighFidelityParams,
    vehicle: VehicleParams,
    ground: GroundField,
) -> tuple[float, float]:
    """(F_req,r, F_req,f) of eq. (H5) (N) at ``rear_pose`` = (x_r, y_r, theta, gamma): centripetal
    (``slip``) plus cross-slope (the site slope, and the seeded terrain with ``disturbances``)."""
    F_req_r = F_req_f = 0.0
    if params.slip:
        F_req_r += N_r / GRAVITY * v * thetadot_k
        F_req_f += N_f / GRAVITY * v_f * (thetadot_k + gdot)
    seeded = params.disturbances
    if seeded or ground.sloped:
        x_r, y_r, theta, gamma = rear_pose
        st, ct = math.sin(theta), math.cos(theta)
        gx, gy = ground.gradient(x_r, y_r, seeded=seeded)
        F_req_r += N_r * (-gx * st + gy * ct)
        phi = theta + gamma
        sp, cp = math.sin(phi), math.cos(phi)
        x_f = x_r + vehicle.L_r * ct + vehicle.L_f * cp
        y_f = y_r + vehicle.L_r * st + vehicle.L_f * sp
        gx, gy = ground.gradient(x_f, y_f, seeded=seeded)
        F_req_f += N_f * (-gx * sp + gy * cp)
    return F_req_r, F_req_f
