"""The closed-loop loading cycle as one Drake diagram (paper Fig. 3).

::

    PlannedTrajectory --plan--> tracker --v_ref--> SpeedController --traction_cmd--> plant
          |                       ^   \\--articulation_rate_cmd--------------------->  |
          |                       |<---------------- state, speed -------------------|
          x_ref --> logger                              true_state, true_speed --> loggers

The tracker ('lpv', 'lti' or 'nl') and the plant ('kinematic' or 'highfidelity') are
swapped by one argument each; all share the same port names. Every parameter lives
in :class:`CycleSettings` (defaults = the paper's values), loadable from YAML.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from wl_drake.errors import SimulationError
from wl_drake.kinematic_plant import LongitudinalParams, make_kinematic_plant, set_plant_initial_state
from wl_drake.mpc_settings import CONTROLLERS, MpcSettings
from wl_drake.plan import Plan
from wl_drake.sensor_dropout import SensorDropout
from wl_drake.speed_controller import SpeedController, SpeedControllerParams
from wl_drake.tracker import FaultInjection, MpcTracker, make_tracker
from wl_drake.trajectory_source import PlannedTrajectory

PLANTS = ("kinematic", "highfidelity")


@dataclass
class CycleSettings:
    """Everything the closed loop needs besides the scenario and the plan."""

    mpc: MpcSettings = field(default_factory=MpcSettings)
    speed_controller: SpeedControllerParams = field(default_factory=SpeedControllerParams)
    longitudinal: LongitudinalParams = field(default_factory=LongitudinalParams)
    """Point-mass longitudinal model of the kinematic plant."""
    lateral_offset: float = 0.5
    """Initial offset of the rear axle from the loading pose, perpendicular to the rear
    heading, positive to the left (m); the paper uses 0.5 m."""
    heading_offset: float = 0.0
    """Initial heading offset (rad)."""
    log_period: float = 0.05
    """Logging period of the metrics (s); 20 Hz."""
    seed: int = 0
    """Disturbance / noise seed of the high-fidelity plant and of fault injection."""
    inject_solver_failure_rate: float = 0.0
    """Probability that a tracker step is treated as a failed solve (fault injection)."""
    sensor_dropout_rate: float = 0.0
    """Probability that a measurement sample is lost and the last one held (fault injection)."""
    highfidelity: dict = field(default_factory=dict)
    """Overrides of the high-fidelity plant's parameters (field -> value)."""


@dataclass(frozen=True)
class CycleSystems:
    """Handles to the named subsystems and loggers of a loading-cycle diagram."""

    source: PlannedTrajectory
    tracker: MpcTracker
    speed_controller: SpeedController
    plant: Diagram
    state_log: VectorLogSink
    """True plant state [x_r, y_r, theta, gamma]."""
    speed_log: VectorLogSink
    """True plant speed."""
    command_log: VectorLogSink
    """Tracker command [v_ref, gdot_cmd]."""
    reference_log: VectorLogSink
    """Held plan reference x_ref."""
    sensor_dropout: SensorDropout | None = None
    """Present when ``sensor_dropout_rate > 0``."""


def initial_state(scenario, settings: CycleSettings) -> np.ndarray:
    """The loading pose moved ``lateral_offset`` to the left of the rear heading."""
    x0 = np.asarray(scenario.loading_pose, float).copy()
    th = x0[2]
    x0[:2] += settings.lateral_offset * np.array([-np.sin(th), np.cos(th)])
    x0[2] += settings.heading_offset
    return x0


def make_plant(plant: str, scenario, plan: Plan, settings: CycleSettings):
    """The plant diagram/system named 'plant' with the shared port names."""
    if plant == "kinematic":
        return make_kinematic_plant(scenario.vehicle, settings.longitudinal)
    if plant == "highfidelity":
        from wl_drake.highfidelity_plant import HighFidelityParams, make_highfidelity_plant
        from wl_drake.config import dataclass_from_mapping

        params = dataclass_from_mapping(HighFidelityParams, settings.highfidelity, "highfidelity")
        return make_highfidelity_plant(scenario.vehicle, params, payload_until_s=plan.half_duration, seed=settings.seed)
    raise ValueError(f"plant: must be one of {PLANTS}, got {plant!r}")


def build_loading_cycle(scenario, plan: Plan, *, controller: str = "lpv", plant: str = "kinematic",
                        settings: CycleSettings | None = None) -> tuple[Diagram, CycleSystems]:
    """Build the closed loop; returns the diagram and handles to its subsystems."""
    settings = settings or CycleSettings()
    if controller not in CONTROLLERS:
        raise ValueError(f"controller: must be one of {CONTROLLERS}, got {controller!r}")
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("trajectory_source", PlannedTrajectory(plan))
    tracker = builder.AddSystem(
        make_tracker(controller, settings.mpc, scenario.vehicle, plan.Ts,
                     faults=FaultInjection(settings.inject_solver_failure_rate, settings.seed))
    )
    speed = builder.AddNamedSystem("speed_controller", SpeedController(params=settings.speed_controller))
    plant_sys = make_plant(plant, scenario, plan, settings)
    plant_sys.set_name("plant")
    builder.AddSystem(plant_sys)
    c = builder.Connect
    c(source.GetOutputPort("plan"), tracker.GetInputPort("plan"))
    measured_state, measured_speed = plant_sys.GetOutputPort("state"), plant_sys.GetOutputPort("speed")
    dropout = None
    if settings.sensor_dropout_rate > 0.0:
        dropout = builder.AddNamedSystem(
            "sensor_dropout", SensorDropout(rate=settings.sensor_dropout_rate, period=plan.Ts, seed=settings.seed))
        c(measured_state, dropout.GetInputPort("state_in"))
        c(measured_speed, dropout.GetInputPort("speed_in"))
        measured_state, measured_speed = dropout.GetOutputPort("state"), dropout.GetOutputPort("speed")
    c(measured_state, tracker.GetInputPort("state"))
    c(measured_speed, tracker.GetInputPort("speed"))
    c(tracker.GetOutputPort("v_ref"), speed.GetInputPort("v_ref"))
    # The speed loop runs on the machine at a high rate: it sees the plant's speed directly.
    c(plant_sys.GetOutputPort("speed"), speed.GetInputPort("speed"))
    c(speed.GetOutputPort("traction_cmd"), plant_sys.GetInputPort("traction_cmd"))
    c(tracker.GetOutputPort("articulation_rate_cmd"), plant_sys.GetInputPort("articulation_rate_cmd"))

    def log(name, port, n):
        sink = builder.AddNamedSystem(name, VectorLogSink(n, settings.log_period))
        c(port, sink.get_input_port())
        return sink

    systems = CycleSystems(
        source=source,
        tracker=tracker,
        speed_controller=speed,
        plant=plant_sys,
        state_log=log("state_logger", plant_sys.GetOutputPort("true_state"), 4),
        speed_log=log("speed_logger", plant_sys.GetOutputPort("true_speed"), 1),
        command_log=log("command_logger", tracker.GetOutputPort("u_cmd"), 2),
        reference_log=log("reference_logger", source.GetOutputPort("x_ref"), 4),
        sensor_dropout=dropout,
    )
    diagram = builder.Build()
    diagram.set_name("loading_cycle")
    return diagram, systems


@dataclass
class RunResult:
    """Logged signals of one closed-loop run (uniform rate ``log_period``)."""

    t: np.ndarray
    x: np.ndarray
    """True state (K, 4)."""
    speed: np.ndarray
    """True speed (K,)."""
    u_cmd: np.ndarray
    """Tracker command [v_ref, gdot_cmd] (K, 2)."""
    x_ref: np.ndarray
    """Held plan reference (K, 4)."""
    step_times: np.ndarray
    """Tracker update times (s) of each step."""
    step_success: np.ndarray
    step_status: list
    step_injected: np.ndarray
    step_t: np.ndarray
    step_u: np.ndarray
    """Command applied at each tracker step (S, 2)."""
    wall_time_s: float
    sim_time_s: float
    sensor_dropouts: int = 0
    """Measurement samples lost and held (fault injection)."""


def simulate_cycle(diagram: Diagram, systems: CycleSystems, scenario, plan: Plan, settings: CycleSettings | None = None,
                   *, t_final: float | None = None, progress=None) -> RunResult:
    """Run the cycle from the offset loading pose, at rest; returns the logs."""
    settings = settings or CycleSettings()
    t_final = 2 * plan.half_duration if t_final is None else t_final
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant = systems.plant
    pctx = plant.GetMyMutableContextFromRoot(root)
    x0 = initial_state(scenario, settings)
    if hasattr(plant, "set_initial_state"):
        plant.set_initial_state(pctx, x0, 0.0)
    else:
        set_plant_initial_state(plant, pctx, x0, 0.0)
    systems.tracker.reset_stats()
    simulator.Initialize()
    wall0 = time.perf_counter()
    chunk = max(plan.half_duration / 4, 1.0)
    t = 0.0
    while t < t_final - 1e-12:
        t = min(t + chunk, t_final)
        try:
            simulator.AdvanceTo(t)
        except RuntimeError as e:
            # Drake's integrator gives up when the plant's state runs away; say where, and how
            # the tracker was doing, instead of a traceback from inside the Simulator.
            recs = systems.tracker.stats.records
            failed = sum(not r.success for r in recs)
            first = str(e).split(". ")[0]
            raise SimulationError(
                f"the simulation stopped at t = {simulator.get_context().get_time():.2f} s of {t_final:.1f} s: "
                f"{first}; the tracker had {failed} failed steps of {len(recs)}"
            ) from e
        if progress:
            progress(t, t_final)
    wall = time.perf_counter() - wall0
    ctx = simulator.get_context()

    def data(sink):
        lg = sink.FindLog(ctx)
        return lg.sample_times(), lg.data().T

    t_log, x = data(systems.state_log)
    _, v = data(systems.speed_log)
    _, u = data(systems.command_log)
    _, xr = data(systems.reference_log)
    recs = systems.tracker.stats.records
    return RunResult(
        t=t_log, x=x, speed=v[:, 0], u_cmd=u, x_ref=xr,
        step_times=np.array([r.solve_time_s for r in recs]),
        step_success=np.array([r.success for r in recs], dtype=bool),
        step_status=[r.status for r in recs],
        step_injected=np.array([r.injected for r in recs], dtype=bool),
        step_t=np.array([r.t for r in recs]),
        step_u=np.array([r.u for r in recs]).reshape(-1, 2),
        wall_time_s=wall,
        sim_time_s=float(t_final),
        sensor_dropouts=(systems.sensor_dropout.dropouts(systems.sensor_dropout.GetMyContextFromRoot(ctx))
                         if systems.sensor_dropout is not None else 0),
    )
