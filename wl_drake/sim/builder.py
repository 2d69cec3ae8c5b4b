r"""The closed-loop loading cycle as one Drake diagram (paper Fig. 3).

::

    PlanSource --plan--> tracker --v_ref--> SpeedController --traction_cmd--> plant
          |                       ^   \--articulation_rate_cmd--------------------->  |
          |                       |<---------------- state, speed -------------------|
          x_ref --> logger                              true_state, true_speed --> loggers

The tracker and the plant are swapped by one argument each, a name of the registry
(:mod:`wl_drake.plugins`: 'lpv', 'lti', 'nl' or a plugin's; 'kinematic', 'highfidelity',
'multibody' or a plugin's); all share the same port names. Every parameter lives
in :class:`CycleSettings` (defaults = the paper's values), loadable from YAML.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from wl_drake.control import (
    STEP_INFO_FIELDS,
    STOP_FIELDS,
    DisturbanceEstimator,
    FaultInjection,
    MpcTracker,
    PlanSource,
    SafetySupervisor,
    SpeedController,
    make_tracker,
    tracker_class,
    tracker_options,
)
from wl_drake.planning import Plan
from wl_drake.plants import Plant, SensorDropout
from wl_drake.sim.plants import make_plant, plant_spec
from wl_drake.sim.settings import CycleSettings, check_settings_for_site
from wl_drake.site import validate_tree


@dataclass(frozen=True)
class CycleSystems:
    """Handles to the named subsystems and loggers of a loading-cycle diagram."""

    source: PlanSource
    tracker: MpcTracker
    speed_controller: SpeedController
    plant: Plant
    state_log: VectorLogSink
    """True plant state [x_r, y_r, theta, gamma]."""
    speed_log: VectorLogSink
    """True plant speed."""
    command_log: VectorLogSink
    """Command sent to the machine [v_ref, gdot_cmd]: the tracker's, or the supervisor's when it is on."""
    reference_log: VectorLogSink
    """Held plan reference x_ref."""
    step_log: VectorLogSink
    """The tracker's ``step_info`` at its period: the record of every step."""
    supervisor: SafetySupervisor | None = None
    """Present when ``settings.supervisor.enabled``."""
    estimator: DisturbanceEstimator | None = None
    """Present when the estimator resolves to 'kf' (``settings.estimator``)."""
    stop_log: VectorLogSink | None = None
    """The supervisor's ``stop`` at the tracker period (every stop, released ones too); with the supervisor."""
    sensor_dropout: SensorDropout | None = None
    """Present when ``sensor_dropout_rate > 0``."""
    force_log: VectorLogSink | None = None
    """[traction_force, brake_force] (N) of a plant that has them, with ``log_forces`` (a shift's energy)."""


def initial_state(scenario, settings: CycleSettings) -> np.ndarray:
    """The loading pose moved ``lateral_offset`` to the left of the rear heading."""
    x0 = np.asarray(scenario.loading_pose, float).copy()
    th = x0[2]
    x0[:2] += settings.lateral_offset * np.array([-np.sin(th), np.cos(th)])
    x0[2] += settings.heading_offset
    return x0


def build_loading_cycle(
    scenario,
    plan: Plan,
    *,
    controller: str = "lpv",
    plant: str = "kinematic",
    settings: CycleSettings | None = None,
    log_forces: bool = False,
) -> tuple[Diagram, CycleSystems]:
    """Build the closed loop; returns the diagram and handles to its subsystems.

    ``log_forces``: also log the plant's traction and brake forces (the high-fidelity plant has them).
    ``settings`` are validated here (:func:`wl_drake.site.validate_tree`): this is where a
    configuration made in Python enters; a bad one raises a :class:`~wl_drake.site.ConfigError`
    naming the field.
    """
    settings = settings or CycleSettings()
    tracker_class(controller)
    spec = plant_spec(plant)
    validate_tree(settings, source="settings")
    check_settings_for_site(settings, scenario.vehicle)
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("trajectory_source", PlanSource(plan, scenario, settings.replan))
    tracker = builder.AddSystem(
        make_tracker(
            controller,
            settings.mpc,
            scenario.vehicle,
            plan.Ts,
            faults=FaultInjection(settings.inject_solver_failure_rate, settings.seed),
            obstacles=scenario.rectangles(),
            identified_model=spec.identified_model,
            options=tracker_options(controller, settings.trackers.get(controller)),
        )
    )
    speed = builder.AddNamedSystem("speed_controller", SpeedController(params=settings.speed_controller))
    plant_sys = make_plant(plant, scenario, plan, settings)
    builder.AddSystem(plant_sys)
    c = builder.Connect
    c(source.GetOutputPort("plan"), tracker.GetInputPort("plan"))
    measured_state, measured_speed = plant_sys.GetOutputPort("state"), plant_sys.GetOutputPort("speed")
    dropout = None
    if settings.sensor_dropout_rate > 0.0:
        dropout = builder.AddNamedSystem(
            "sensor_dropout", SensorDropout(rate=settings.sensor_dropout_rate, period=plan.Ts, seed=settings.seed)
        )
        c(measured_state, dropout.GetInputPort("state_in"))
        c(measured_speed, dropout.GetInputPort("speed_in"))
        measured_state, measured_speed = dropout.GetOutputPort("state"), dropout.GetOutputPort("speed")
    c(measured_state, tracker.GetInputPort("state"))
    c(measured_speed, tracker.GetInputPort("speed"))
    # The command the machine gets: the tracker's, or the supervisor's approval of it.
    commands = tracker
    supervisor = None
    if settings.supervisor.enabled:
        supervisor = builder.AddNamedSystem(
            "supervisor", SafetySupervisor(scenario.rectangles(), scenario.vehicle, plan.Ts, settings.supervisor)
        )
        c(measured_state, supervisor.GetInputPort("state"))
        c(measured_speed, supervisor.GetInputPort("speed"))
        c(tracker.GetOutputPort("u_cmd"), supervisor.GetInputPort("u_cmd"))
        c(source.GetOutputPort("obstacles"), supervisor.GetInputPort("obstacles"))
        commands = supervisor
    if settings.replan.policy != "never":
        c(measured_state, source.GetInputPort("state"))
        c(measured_speed, source.GetInputPort("speed"))
        c(commands.GetOutputPort("u_cmd"), source.GetInputPort("u_cmd"))
        if supervisor is not None:
            c(supervisor.GetOutputPort("stop"), source.GetInputPort("stop"))
            c(source.GetOutputPort("revision"), supervisor.GetInputPort("revision"))
    estimator = None
    if settings.estimator.resolved(spec.estimator) == "kf":
        core = tracker.core
        estimator = builder.AddNamedSystem(
            "estimator",
            DisturbanceEstimator(core.actuators, scenario.vehicle, plan.Ts, plan.half_end(0), settings.estimator),
        )
        c(measured_state, estimator.GetInputPort("state"))
        c(measured_speed, estimator.GetInputPort("speed"))
        c(commands.GetOutputPort("u_cmd"), estimator.GetInputPort("u_cmd"))
        c(estimator.GetOutputPort("estimate"), tracker.GetInputPort("estimate"))
        c(source.GetOutputPort("plan"), estimator.GetInputPort("plan"))
    c(commands.GetOutputPort("v_ref"), speed.GetInputPort("v_ref"))
    # The speed loop runs on the machine at a high rate: it sees the plant's speed directly.
    c(plant_sys.GetOutputPort("speed"), speed.GetInputPort("speed"))
    c(speed.GetOutputPort("traction_cmd"), plant_sys.GetInputPort("traction_cmd"))
    c(commands.GetOutputPort("articulation_rate_cmd"), plant_sys.GetInputPort("articulation_rate_cmd"))

    def log(name, port, n, period=settings.log_period):
        sink = builder.AddNamedSystem(name, VectorLogSink(n, period))
        c(port, sink.get_input_port())
        return sink

    force_log = None
    if log_forces and plant_sys.HasOutputPort("traction_force"):
        forces = builder.AddNamedSystem("forces", Multiplexer([1, 1]))
        c(plant_sys.GetOutputPort("traction_force"), forces.get_input_port(0))
        c(plant_sys.GetOutputPort("brake_force"), forces.get_input_port(1))
        force_log = log("force_logger", forces.get_output_port(0), 2)
    systems = CycleSystems(
        source=source,
        tracker=tracker,
        speed_controller=speed,
        plant=plant_sys,
        state_log=log("state_logger", plant_sys.GetOutputPort("true_state"), 4),
        speed_log=log("speed_logger", plant_sys.GetOutputPort("true_speed"), 1),
        command_log=log("command_logger", commands.GetOutputPort("u_cmd"), 2),
        reference_log=log("reference_logger", source.GetOutputPort("x_ref"), 4),
        step_log=log("step_logger", tracker.GetOutputPort("step_info"), len(STEP_INFO_FIELDS), plan.Ts),
        sensor_dropout=dropout,
        force_log=force_log,
        supervisor=supervisor,
        estimator=estimator,
        stop_log=log("stop_logger", supervisor.GetOutputPort("stop"), len(STOP_FIELDS), plan.Ts)
        if supervisor is not None
        else None,
    )
    diagram = builder.Build()
    diagram.set_name("loading_cycle")
    return diagram, systems
