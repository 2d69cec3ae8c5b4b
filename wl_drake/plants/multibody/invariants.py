"""The issue's invariants of the multibody plant as measurements: each runs the plant and returns numbers.

``tests/plants/test_multibody_plant.py`` asserts on them and ``scripts/bench_multibody.py --invariants``
prints them (docs/multibody_plant.md):

* :func:`kinematic_gap`: the kinematic model (eq. 1) fed the plant's measured speed and articulation
  rate, against the plant's own rear axle, over the planned cycle's inputs;
* :func:`creep_at_rest`: motion with zero commands at rest;
* :func:`articulation_sweep`: articulating at standstill with the wheels held, and
  :func:`coulomb_articulation`, what a rigid machine on Coulomb point contacts does there;
* :func:`payload_response`: the mass and the acceleration before and after the dump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wl_drake.planning import Plan
from wl_drake.plants.multibody.harness import OpenLoopLog, kinematic_replay, plan_inputs, run_open_loop
from wl_drake.plants.multibody.rest import rest_pose, wheel_centres
from wl_drake.plants.multibody.system import MultibodyWheelLoader

PARKING_BRAKE = 1e7
"""Wheel-joint damping of held brakes (N m s/rad): 30 kNm of scrub torque turns a wheel 3 mrad/s."""


def _moved(log: OpenLoopLog) -> np.ndarray:
    """Distance of the rear-axle centre from its start at each log instant (m)."""
    pose = log.signals["true_state"]
    return np.hypot(pose[:, 0] - pose[0, 0], pose[:, 1] - pose[0, 1])


@dataclass(frozen=True)
class KinematicGap:
    """The kinematic replay of a run against the run."""

    max_gap_m: float
    """Largest distance between the replayed and the plant's rear axle (m)."""
    travelled_m: float
    """Distance the rear axle travelled (m)."""
    log: OpenLoopLog
    """The run."""


def kinematic_gap(plant: MultibodyWheelLoader, plan: Plan, speed_controller) -> KinematicGap:
    """Drive the planned cycle's inputs open loop (speed loop closed by ``speed_controller``), logged at
    every plant step, and replay the kinematic model on the measured speed and articulation rate."""
    times, inputs = plan_inputs(plan)
    step = plant.params.time_step
    log = run_open_loop(
        plant,
        times=times,
        commands=inputs,
        duration=plan.end_time,
        initial_state=plan.halves[0].x[0],
        log_period=step,
        speed_controller=speed_controller,
    )
    path = kinematic_replay(log, plant.vehicle)
    pose = log.signals["true_state"]
    gap = np.hypot(path[:, 0] - pose[:, 0], path[:, 1] - pose[:, 1])
    travelled = float(np.sum(np.abs(log.signals["true_speed"][:, 0])) * step)
    return KinematicGap(float(gap.max()), travelled, log)


@dataclass(frozen=True)
class Creep:
    """Motion at rest under zero commands."""

    moved_m: float
    """Largest distance of the rear axle from its start (m)."""
    heading_rad: float
    """Largest change of theta (rad)."""
    articulation_rad: float
    """Largest change of gamma (rad)."""


def creep_at_rest(plant: MultibodyWheelLoader, *, duration: float = 10.0, pose=(3.0, 4.0, 0.5, 0.0)) -> Creep:
    """Start at rest at ``pose`` and hold zero commands for ``duration`` s."""
    log = run_open_loop(
        plant, times=[0.0], commands=[[0.0, 0.0]], duration=duration, initial_state=pose, log_period=0.1
    )
    change = np.abs(log.signals["true_state"] - log.signals["true_state"][0])
    return Creep(float(_moved(log).max()), float(change[:, 2].max()), float(change[:, 3].max()))


@dataclass(frozen=True)
class Sweep:
    """Articulating at standstill."""

    max_error_rad: float
    """Largest |q_d - gamma|: the servo's reference against the joint (rad)."""
    final_articulation_rad: float
    """gamma at the end (rad)."""
    rear_axle_moved_m: float
    """Largest distance of the rear axle from its start (m)."""
    heading_change_rad: float
    """theta at the end less theta at the start (rad)."""


def articulation_sweep(
    plant: MultibodyWheelLoader, *, start: float = -0.4, end: float = 0.4, parking_brake: float = PARKING_BRAKE
) -> Sweep:
    """From ``start`` to ``end`` (rad) at the flow limit, then 2 s of holding, wheels damped by ``parking_brake``."""
    rate = plant.params.steering.max_rate * np.sign(end - start)
    sweep = abs(end - start) / abs(rate)
    log = run_open_loop(
        plant,
        times=[0.0, 0.5, 0.5 + sweep],
        commands=[[0.0, 0.0], [0.0, rate], [0.0, 0.0]],
        duration=2.5 + sweep,
        initial_state=(0.0, 0.0, 0.0, start),
        log_period=0.01,
        parking_brake=parking_brake,
    )
    pose = log.signals["true_state"]
    error = log.signals["articulation_desired"][:, 0] - pose[:, 3]
    return Sweep(
        float(np.abs(error).max()), float(pose[-1, 3]), float(_moved(log).max()), float(pose[-1, 2] - pose[0, 2])
    )


def _braked_rates(loads, centres, joint) -> np.ndarray:
    """[v_x, v_y, omega_r] of the rear frame per unit articulation rate that minimise sum_i N_i |v_i|.

    ``centres`` (4, 2): the wheels' ground points in the rear frame (rear, rear, front, front); a rear
    wheel moves with the rear frame, v_i = v + omega_r x p_i; a front one with the front frame,
    v_i = v + omega_r x J + (omega_r + 1) x (p_i - J). Convex (a weighted sum of norms of affine maps):
    iteratively reweighted least squares.
    """
    rows, offsets = [], []
    for i, (x, y) in enumerate(centres):
        rows.append(np.array([[1.0, 0.0, -y], [0.0, 1.0, x]]))
        offsets.append(np.zeros(2) if i < 2 else np.array([-(y - joint[1]), x - joint[0]]))
    z = np.zeros(3)
    for _ in range(200):
        weights = [N / max(float(np.linalg.norm(A @ z + b)), 1e-9) for N, A, b in zip(loads, rows, offsets)]
        normal = sum(w * A.T @ A for w, A in zip(weights, rows))
        z_next = np.linalg.solve(normal, -sum(w * A.T @ b for w, A, b in zip(weights, rows, offsets)))
        if np.max(np.abs(z_next - z)) < 1e-12:
            return z_next
        z = z_next
    return z


def coulomb_articulation(
    params, vehicle, payload_mass: float, *, start: float = -0.4, end: float = 0.4, steps: int = 20
) -> tuple[float, float]:
    """(rear-axle displacement (m), heading change (rad)) of :func:`articulation_sweep` for a rigid machine on
    Coulomb point contacts with locked wheels, quasi-static (no inertia, no tyre compliance).

    Coulomb friction takes the motion of least friction power sum_i mu N_i |v_i| (the principle of
    maximum dissipation) that gives the commanded articulation rate; mu cancels, so only the wheel loads
    N_i (:func:`~wl_drake.plants.multibody.rest.rest_pose` at each gamma) and the geometry decide. The
    rates of :func:`_braked_rates` are integrated over gamma by the midpoint rule.
    """
    k = (1.0, 1.0)  # any equal stiffness: the loads are k delta_i
    joint = (vehicle.L_r, 0.0)
    pose, moved = np.zeros(3), 0.0
    width = (end - start) / steps
    for j in range(steps):
        gamma = start + (j + 0.5) * width
        loads = rest_pose(params, vehicle, payload_mass, gamma, k).wheel_sinks
        v_x, v_y, omega = _braked_rates(loads, wheel_centres(vehicle, params.wheels.track, gamma), joint) * width
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose += [c * v_x - s * v_y, s * v_x + c * v_y, omega]
        moved = max(moved, math.hypot(pose[0], pose[1]))
    return moved, float(pose[2])


@dataclass(frozen=True)
class PayloadResponse:
    """A constant traction command through the dump."""

    mass_before_kg: float
    """``CalcTotalMass`` at the start (kg)."""
    mass_after_kg: float
    """``CalcTotalMass`` at the end (kg)."""
    acceleration_before: float
    """Mean acceleration over the last 0.5 s before ``payload_until_s`` (m/s^2)."""
    acceleration_after: float
    """Mean acceleration over 0.5 s from 1 s after the dump ends (m/s^2)."""
    log: OpenLoopLog
    """The run."""


def payload_response(plant: MultibodyWheelLoader, *, command: float = 25_000.0) -> PayloadResponse:
    """Drive at ``command`` N from rest until 2.5 s after the dump."""
    until = plant.payload_until_s
    dumped = until + plant.params.bodies.dump_duration_s
    context = plant.CreateDefaultContext()
    plant.set_initial_state(context, (0.0, 0.0, 0.0, 0.0))
    before = plant.total_mass(context)
    log = run_open_loop(plant, times=[0.0], commands=[[command, 0.0]], duration=dumped + 2.5, log_period=0.01)
    t, v = log.time, log.signals["true_speed"][:, 0]

    def acceleration(t0: float) -> float:
        i, j = np.searchsorted(t, t0), np.searchsorted(t, t0 + 0.5)
        return float((v[j] - v[i]) / (t[j] - t[i]))

    return PayloadResponse(before, log.total_mass, acceleration(until - 0.5), acceleration(dumped + 1.0), log)
