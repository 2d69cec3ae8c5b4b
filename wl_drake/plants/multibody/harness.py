"""Open-loop runs of the multibody plant: piecewise-constant commands in, logged signals out, timed.

The commands are either [traction_cmd, articulation_rate_cmd] straight to the plant, or
[v_ref, articulation_rate_cmd] with the speed loop closed by a speed controller the caller passes
(the machine's own speed loop; the ``plants`` layer does not import ``control``), as the planned
cycle's inputs (:func:`plan_inputs`) are given. ``scripts/bench_multibody.py`` times both with it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from wl_drake.model import VehicleParams, f_rear
from wl_drake.planning import Plan
from wl_drake.plants.highfidelity.harness import ARTICULATION_STEP, TRACTION_STEP
from wl_drake.plants.multibody.params import MultibodyParams
from wl_drake.plants.multibody.system import MultibodyWheelLoader, make_multibody_plant

LOGGED = (
    "true_state",
    "state",
    "true_speed",
    "speed",
    "articulation_rate",
    "articulation_desired",
    "traction_force",
    "brake_force",
)
"""Plant outputs an :class:`OpenLoopLog` holds."""


@dataclass(frozen=True)
class OpenLoopLog:
    """Logged signals of an open-loop run (rows: log instants)."""

    time: np.ndarray
    """Log instants (s), (K,)."""
    signals: dict[str, np.ndarray]
    """Each of :data:`LOGGED` as (K, size)."""
    total_mass: float
    """``CalcTotalMass`` at the end (kg)."""
    wall_time_s: float
    """Wall time of the stepping alone (s)."""
    simulated_s: float
    """Simulated duration (s)."""

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_s / self.wall_time_s


def plan_inputs(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """The planned cycle's inputs ``(times, [v, gdot])``, each knot's input held over its step."""
    times = [half.t[:-1] + plan.half_start(k) for k, half in enumerate(plan.halves)]
    inputs = [half.u[:-1] for half in plan.halves]
    return np.concatenate(times), np.vstack(inputs)


def run_open_loop(
    plant: MultibodyWheelLoader,
    *,
    times,
    commands,
    duration: float,
    initial_state=(0.0, 0.0, 0.0, 0.0),
    initial_speed: float = 0.0,
    log_period: float = 0.02,
    parking_brake: float = 0.0,
    speed_controller=None,
) -> OpenLoopLog:
    """Drive ``plant`` with ``commands[i]`` from ``times[i]`` (held) for ``duration`` s.

    ``commands[i]`` = [traction_cmd, articulation_rate_cmd], or [v_ref, articulation_rate_cmd] when
    a ``speed_controller`` (a System with inputs ``v_ref``, ``speed`` and output ``traction_cmd``,
    e.g. ``wl_drake.control.SpeedController``) closes the speed loop on the measured ``speed``.
    ``parking_brake``: wheel-joint damping (N m s/rad) throughout, see
    :meth:`MultibodyWheelLoader.set_parking_brake`. The payload follows
    the plant's schedule (:meth:`MultibodyWheelLoader.advance_to`).
    """
    times = np.asarray(times, dtype=float)
    commands = np.asarray(commands, dtype=float).reshape(len(times), 2)
    if times[-1] < duration:
        times = np.append(times, duration + 1.0)
        commands = np.vstack([commands, commands[-1]])
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    source = builder.AddNamedSystem("commands", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, commands.T)))
    demux = builder.AddNamedSystem("command_demux", Demultiplexer(2))
    builder.Connect(source.get_output_port(), demux.get_input_port())
    traction = demux.get_output_port(0)  # Demultiplexer ports are unnamed
    if speed_controller is not None:
        builder.AddNamedSystem("speed_controller", speed_controller)
        builder.Connect(traction, speed_controller.GetInputPort("v_ref"))
        builder.Connect(plant.GetOutputPort("speed"), speed_controller.GetInputPort("speed"))
        traction = speed_controller.GetOutputPort("traction_cmd")
    builder.Connect(traction, plant.GetInputPort("traction_cmd"))
    builder.Connect(demux.get_output_port(1), plant.GetInputPort("articulation_rate_cmd"))
    loggers = {name: LogVectorOutput(plant.GetOutputPort(name), builder, log_period) for name in LOGGED}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    context = plant.GetMyMutableContextFromRoot(root)
    plant.set_initial_state(context, initial_state, initial_speed)
    plant.set_parking_brake(context, parking_brake)
    simulator.Initialize()
    start = time.perf_counter()
    plant.advance_to(simulator, duration)
    wall = time.perf_counter() - start
    first = loggers[LOGGED[0]].FindLog(root)
    return OpenLoopLog(
        time=first.sample_times(),
        signals={name: logger.FindLog(root).data().T for name, logger in loggers.items()},
        total_mass=plant.total_mass(context),
        wall_time_s=wall,
        simulated_s=duration,
    )


def kinematic_replay(log: OpenLoopLog, vehicle: VehicleParams) -> np.ndarray:
    """The kinematic model (eq. 1) fed the run's measured ``speed`` and ``articulation_rate``, from its
    first ``true_state``: (K, 4) poses at the log instants (Heun's method over each log interval).

    With no lateral tyre slip this is the plant's own path; the difference measures the slip.
    """
    speed = log.signals["speed"][:, 0]
    rate = log.signals["articulation_rate"][:, 0]
    x = np.array(log.signals["true_state"][0], dtype=float)
    path = [x]
    for k in range(len(log.time) - 1):
        h = log.time[k + 1] - log.time[k]
        slope = f_rear(x, (speed[k], rate[k]), vehicle)
        ahead = f_rear(x + h * slope, (speed[k + 1], rate[k + 1]), vehicle)
        x = x + 0.5 * h * (slope + ahead)
        path.append(x)
    return np.array(path)


def step_responses(vehicle: VehicleParams, params: MultibodyParams | None = None) -> dict[str, OpenLoopLog]:
    """The high-fidelity plant's open-loop step responses on this plant (same names, sequences,
    durations): ``traction_empty``, ``traction_loaded`` (``TRACTION_STEP``), ``articulation``
    (``ARTICULATION_STEP``, empty, at rest, wheels free)."""
    runs = {}
    for name, until in (("traction_empty", -1e3), ("traction_loaded", 1e3)):
        runs[name] = run_open_loop(
            make_multibody_plant(vehicle, params, payload_until_s=until),
            times=[t for t, _ in TRACTION_STEP],
            commands=[[f, 0.0] for _, f in TRACTION_STEP],
            duration=14.0,
            log_period=0.01,
        )
    runs["articulation"] = run_open_loop(
        make_multibody_plant(vehicle, params, payload_until_s=-1e3),
        times=[t for t, _ in ARTICULATION_STEP],
        commands=[[0.0, r] for _, r in ARTICULATION_STEP],
        duration=8.0,
        log_period=0.01,
    )
    return runs
