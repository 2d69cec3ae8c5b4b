"""Open-loop experiments on the high-fidelity plant: step responses and the simulation-speed benchmark.

:func:`simulate_open_loop` drives the plant with piecewise-constant commands and logs every signal;
:func:`step_responses` and :func:`benchmark_commands` are the experiments that
``scripts/step_response.py`` plots and times (results in ``docs/highfidelity_plant.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from wl_drake.model import VehicleParams
from wl_drake.plants.highfidelity.params import HighFidelityParams
from wl_drake.plants.highfidelity.system import make_highfidelity_plant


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
            vehicle,
            params,
            times=traction_times,
            commands=traction,
            duration=14.0,
            payload_until_s=until,
            log_period=0.01,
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
