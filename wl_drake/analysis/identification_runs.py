"""The experiments of system identification: command signals, the closed speed loop; the figure and table.

The plant is driven through the ports the trackers use: a command source gives the speed
reference ``v_ref`` to a :class:`~wl_drake.control.SpeedController`, whose ``traction_cmd`` drives
the plant (fed back with the measured ``speed``), and the articulation-rate command straight to
``articulation_rate_cmd``::

    commands --[v_ref]--> speed_controller --[traction_cmd]--> plant --[speed]--> speed_controller
        \\--------------[articulation_rate_cmd]-----------------> plant

Two signals per payload state (:func:`fit_signal`, :func:`held_out_signal`): the fit signal (speed
steps, then a chirp; articulation-rate pulses above and below the steering's flow limit, then a
chirp) is the only one the fit sees; the test signal (other steps and pulses) is held out to
measure the fit. Both are sampled on one grid and reach the plant linearly interpolated between
samples (``PiecewisePolynomial.FirstOrderHold``), exactly as :mod:`wl_drake.analysis.identification`
interpolates them when it predicts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from wl_drake.control import SpeedController, SpeedControllerParams
from wl_drake.model import VehicleParams
from wl_drake.sim import CycleSettings, build_plant

SAMPLE_PERIOD = 0.01
"""Grid of the command signals and of the logs (s)."""

PAYLOAD_STATES = ("empty", "loaded")
"""The payload states identified, in this order."""

PAYLOAD_HORIZON_S = 1e4
"""|payload_until_s| (s): the payload stays on board (loaded) or was dumped long before t = 0 (empty)."""


@dataclass(frozen=True)
class CommandSignal:
    """Commands on a uniform grid (rows: samples), starting from rest."""

    time: np.ndarray
    """Sample instants (s), 0, dt, 2 dt, ..."""
    v_ref: np.ndarray
    """Speed reference of the speed controller (m/s)."""
    rate_cmd: np.ndarray
    """Articulation-rate command (rad/s)."""


@dataclass(frozen=True)
class ExperimentRun:
    """Logged response of the plant to one :class:`CommandSignal` (rows: the signal's samples)."""

    signal: CommandSignal
    speed: np.ndarray
    """True rear-axle speed (m/s)."""
    articulation_rate: np.ndarray
    """Actual articulation rate (rad/s): the plant's ``articulation_rate`` port when it has one,
    else the central difference of the true articulation angle."""
    articulation: np.ndarray
    """True articulation angle gamma (rad)."""


def _grid(duration: float) -> np.ndarray:
    return np.arange(round(duration / SAMPLE_PERIOD) + 1) * SAMPLE_PERIOD


def _steps(t: np.ndarray, steps) -> np.ndarray:
    """Piecewise constant: ``value`` from ``start`` on for each ``(start, value)``; 0 before the first."""
    out = np.zeros_like(t)
    for start, value in steps:
        out[t >= start - 1e-9] = value
    return out


def _pulses(t: np.ndarray, start: float, amplitude: float, width: float) -> np.ndarray:
    """+a for ``width``, -a for 2 ``width``, +a for ``width``: the articulation returns to where it was."""
    return _steps(
        t, ((start, amplitude), (start + width, -amplitude), (start + 3 * width, amplitude), (start + 4 * width, 0.0))
    )


def _chirp(t: np.ndarray, start: float, end: float, f0: float, f1: float) -> np.ndarray:
    """sin of a linear chirp from ``f0`` to ``f1`` Hz over [start, end); 0 outside."""
    tau = np.clip(t - start, 0.0, end - start)
    phase = 2 * np.pi * (f0 * tau + 0.5 * (f1 - f0) / (end - start) * tau**2)
    return np.where((t >= start) & (t < end), np.sin(phase), 0.0)


def fit_signal() -> CommandSignal:
    """The signal the fit sees (42 s): speed steps 0 -> 1.0 -> 1.6 -> 0.8 m/s, then a chirp
    1.2 +- 0.4 m/s from 0.05 to 1 Hz; articulation-rate pulses of +-0.45 rad/s (above the high-fidelity
    plant's 0.3 rad/s flow limit) and +-0.15 rad/s, then a chirp of +-0.12 rad/s from 0.15 to 1.5 Hz."""
    t = _grid(42.0)
    v_ref = _steps(t, ((1.0, 1.0), (7.0, 1.6), (13.0, 0.8), (19.0, 1.2)))
    v_ref = v_ref + 0.4 * _chirp(t, 19.0, 39.0, 0.05, 1.0)
    rate = _pulses(t, 2.0, 0.45, 0.6) + _pulses(t, 8.0, 0.15, 1.5) + 0.12 * _chirp(t, 20.0, 38.0, 0.15, 1.5)
    return CommandSignal(time=t, v_ref=v_ref, rate_cmd=rate)


def held_out_signal() -> CommandSignal:
    """The held-out signal (24 s): speed steps 0 -> 1.2 -> 2.0 -> 0.5 -> 1.4 m/s; articulation-rate
    pulses of +-0.35 rad/s (rate limited) and +-0.1 rad/s."""
    t = _grid(24.0)
    v_ref = _steps(t, ((1.0, 1.2), (7.0, 2.0), (13.0, 0.5), (19.0, 1.4)))
    rate = _pulses(t, 2.0, 0.35, 0.8) + _pulses(t, 10.0, 0.1, 2.0)
    return CommandSignal(time=t, v_ref=v_ref, rate_cmd=rate)


def make_identification_plant(plant: str, vehicle: VehicleParams, settings: CycleSettings, *, loaded: bool, seed: int):
    """The plant named ``plant`` (any installed one) with the payload on board throughout (``loaded``) or never.

    A plant without a payload (its spec's ``has_payload``, the kinematic one) is the same machine in both.
    """
    until = PAYLOAD_HORIZON_S if loaded else -PAYLOAD_HORIZON_S
    return build_plant(plant, vehicle, settings, payload_until_s=until, seed=seed)


def run_experiment(plant, signal: CommandSignal, *, speed_params: SpeedControllerParams | None = None) -> ExperimentRun:
    """Simulate the closed speed loop and the articulation servo of ``plant`` on ``signal``, from rest."""
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    commands = np.vstack([signal.v_ref, signal.rate_cmd])
    source = builder.AddNamedSystem(
        "commands", TrajectorySource(PiecewisePolynomial.FirstOrderHold(signal.time, commands))
    )
    demux = builder.AddNamedSystem("command_demux", Demultiplexer(2))
    speed = builder.AddNamedSystem("speed_controller", SpeedController(params=speed_params))
    builder.Connect(source.get_output_port(), demux.get_input_port())
    builder.Connect(demux.get_output_port(0), speed.GetInputPort("v_ref"))  # Demultiplexer ports are unnamed
    builder.Connect(demux.get_output_port(1), plant.GetInputPort("articulation_rate_cmd"))
    builder.Connect(plant.GetOutputPort("speed"), speed.GetInputPort("speed"))
    builder.Connect(speed.GetOutputPort("traction_cmd"), plant.GetInputPort("traction_cmd"))
    names = ["true_speed", "true_state"] + (["articulation_rate"] if plant.HasOutputPort("articulation_rate") else [])
    loggers = {name: LogVectorOutput(plant.GetOutputPort(name), builder, SAMPLE_PERIOD) for name in names}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(context), (0.0, 0.0, 0.0, 0.0), 0.0)
    simulator.Initialize()
    simulator.AdvanceTo(float(signal.time[-1]))

    def logged(name: str) -> np.ndarray:
        log = loggers[name].FindLog(context)
        # The logger samples at k dt as the grid does; interpolation only guards against a missing last sample.
        return np.column_stack([np.interp(signal.time, log.sample_times(), row) for row in log.data()])

    gamma = logged("true_state")[:, 3]
    rate = logged("articulation_rate")[:, 0] if "articulation_rate" in loggers else np.gradient(gamma, signal.time)
    return ExperimentRun(signal=signal, speed=logged("true_speed")[:, 0], articulation_rate=rate, articulation=gamma)


def residual_figure(
    runs: dict[str, ExperimentRun], predictions: dict[str, tuple[np.ndarray, np.ndarray]], *, title: str = ""
) -> Figure:
    """Measured and predicted responses on the held-out signal, and their residual, per payload state.

    ``runs[state]``: the test run; ``predictions[state]``: (speed, articulation rate) of the fitted model.
    """
    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    axes = fig.subplots(2, len(runs), squeeze=False, sharex=True)
    for col, (state, run) in enumerate(runs.items()):
        t = run.signal.time
        speed, rate = predictions[state]
        for row, (measured, predicted, command, unit, name) in enumerate(
            (
                (run.speed, speed, run.signal.v_ref, "m/s", "speed"),
                (run.articulation_rate, rate, run.signal.rate_cmd, "rad/s", "articulation rate"),
            )
        ):
            ax = axes[row, col]
            ax.plot(t, command, color="0.6", lw=1.0, ls="--", label="command")
            ax.plot(t, measured, color="C0", lw=1.5, label="plant")
            ax.plot(t, predicted, color="C1", lw=1.2, label="model")
            ax.plot(t, predicted - measured, color="C3", lw=1.0, label="residual (model - plant)")
            ax.axhline(0.0, color="0.3", lw=0.5)
            ax.set_ylabel(f"{name} ({unit})")
            ax.set_title(f"{state}: {name}, held-out signal")
            ax.grid(alpha=0.3)
        axes[-1, col].set_xlabel("time (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def identification_table(model) -> str:
    """The fitted numbers of an :class:`~wl_drake.analysis.identification.IdentifiedModel` and their fit,
    one column per payload state."""
    rows = [
        ("speed loop gain K (-)", lambda m: m.speed.gain, "{:.3f}"),
        ("natural frequency w_n (rad/s)", lambda m: m.speed.natural_frequency, "{:.3f}"),
        ("damping zeta (-)", lambda m: m.speed.damping, "{:.3f}"),
        ("dead time theta (s)", lambda m: m.speed.dead_time, "{:.3f}"),
        ("articulation time constant (s)", lambda m: m.articulation.time_constant, "{:.3f}"),
        ("articulation rate limit (rad/s)", lambda m: m.articulation.rate_limit, "{:.3f}"),
        ("speed: variance explained, held out", lambda m: 100 * m.quality.speed_variance_explained, "{:.2f} %"),
        ("speed: RMS error, held out (m/s)", lambda m: m.quality.speed_rms_error, "{:.4f}"),
        ("speed: max error, held out (m/s)", lambda m: m.quality.speed_max_error, "{:.4f}"),
        (
            "articulation: variance explained, held out",
            lambda m: 100 * m.quality.articulation_variance_explained,
            "{:.2f} %",
        ),
        ("articulation: RMS error, held out (rad/s)", lambda m: m.quality.articulation_rms_error, "{:.4f}"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [
        f"identified model of the {model.plant} plant (seed {model.seed})",
        f"{'':<{width}}  {'empty':>10}  {'loaded':>10}",
    ]
    for label, value, fmt in rows:
        lines.append(f"{label:<{width}}  {fmt.format(value(model.empty)):>10}  {fmt.format(value(model.loaded)):>10}")
    return "\n".join(lines)
