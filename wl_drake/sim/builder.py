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

from dataclasses import dataclass, replace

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
    SupervisorSettings,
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


@dataclass(frozen=True)
class ControllerSystems:
    """The controller's side of the loop (:func:`add_controller`): what runs on the controller's computer."""

    source: PlanSource
    tracker: MpcTracker
    commands: object
    """The system whose ``u_cmd``, ``v_ref`` and ``articulation_rate_cmd`` the machine gets: the
    supervisor when it is on, else the tracker."""
    supervisor: SafetySupervisor | None = None
    estimator: DisturbanceEstimator | None = None
    sensor_dropout: SensorDropout | None = None


def add_machine(builder: DiagramBuilder, scenario, plan: Plan, *, plant: str, settings: CycleSettings):
    """The machine's side of the loop: the plant and its speed loop, which runs on the machine at a
    high rate and so sees the plant's speed directly. Returns ``(plant, speed_controller)``; the
    commands' inputs (``speed_controller``'s ``v_ref``, ``plant``'s ``articulation_rate_cmd``) are left
    for the caller to connect."""
    speed = builder.AddNamedSystem("speed_controller", SpeedController(params=settings.speed_controller))
    plant_sys = make_plant(plant, scenario, plan, settings)
    builder.AddSystem(plant_sys)
    builder.Connect(plant_sys.GetOutputPort("speed"), speed.GetInputPort("speed"))
    builder.Connect(speed.GetOutputPort("traction_cmd"), plant_sys.GetInputPort("traction_cmd"))
    return plant_sys, speed


def stopping_settings(settings: CycleSettings, spec, Ts: float, *, flat: bool = True) -> SupervisorSettings:
    """The supervisor's settings with the plant's own stopping model in them (``supervisor.stopping:
    plant`` and a plant whose spec has one, on a flat site), else as set. ``flat``: the site's ground has
    no slope; the plants' own models are measured on flat ground, and on a 15 % grade downhill the speed
    loop does not even hold its reference (2026-12-24), so a sloped site keeps the settings' model."""
    sup = settings.supervisor
    if sup.stopping != "plant" or spec.stopping is None or not flat:
        return sup
    reaction, tau = spec.stopping(settings, Ts)
    return replace(sup, reaction_s=float(reaction), brake_time_constant_s=float(tau))


def connect_commands(builder: DiagramBuilder, commands, speed: SpeedController, plant_sys) -> None:
    """The machine's command inputs from ``commands`` (a system with ``v_ref`` and ``articulation_rate_cmd``)."""
    builder.Connect(commands.GetOutputPort("v_ref"), speed.GetInputPort("v_ref"))
    if commands.HasOutputPort("hold"):  # the supervisor's: a held stop is held by the brake
        builder.Connect(commands.GetOutputPort("hold"), speed.GetInputPort("hold"))
    builder.Connect(commands.GetOutputPort("articulation_rate_cmd"), plant_sys.GetInputPort("articulation_rate_cmd"))


def add_controller(
    builder: DiagramBuilder, scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings
) -> ControllerSystems:
    """The controller's plan source and tracker; :func:`feed_controller` adds the rest of its side once the
    measured state's ports exist. ``plant`` names the machine it expects (its prediction model)."""
    spec = plant_spec(plant)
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
    builder.Connect(source.GetOutputPort("plan"), tracker.GetInputPort("plan"))
    return ControllerSystems(source=source, tracker=tracker, commands=tracker)


def feed_controller(
    builder: DiagramBuilder,
    ctl: ControllerSystems,
    scenario,
    plan: Plan,
    *,
    plant: str,
    settings: CycleSettings,
    state,
    speed,
) -> ControllerSystems:
    """The rest of the controller's side of :func:`add_controller`, fed the measured ``state`` and
    ``speed`` (output ports): as configured the sensor dropout, the supervisor, the replanning and the
    disturbance estimator. Returns the handles with ``commands`` the system the machine obeys."""
    spec = plant_spec(plant)
    source, tracker = ctl.source, ctl.tracker
    c = builder.Connect
    measured_state, measured_speed = state, speed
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
    if settings.mpc.obstacle_rows and tracker.HasInputPort("obstacles"):
        # The clearance rows keep from the site in force (a shift places the truck anew every cycle).
        c(source.GetOutputPort("obstacles"), tracker.GetInputPort("obstacles"))
    # The command the machine gets: the tracker's, or the supervisor's approval of it.
    commands = tracker
    supervisor = None
    if settings.supervisor.enabled:
        supervisor = builder.AddNamedSystem(
            "supervisor",
            SafetySupervisor(
                scenario.rectangles(),
                scenario.vehicle,
                plan.Ts,
                stopping_settings(settings, spec, plan.Ts, flat=scenario.ground.is_flat()),
            ),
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
    return ControllerSystems(
        source=source,
        tracker=tracker,
        commands=commands,
        supervisor=supervisor,
        estimator=estimator,
        sensor_dropout=dropout,
    )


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
    check_loop_inputs(scenario, controller=controller, plant=plant, settings=settings)
    builder = DiagramBuilder()
    ctl = add_controller(builder, scenario, plan, controller=controller, plant=plant, settings=settings)
    plant_sys, speed = add_machine(builder, scenario, plan, plant=plant, settings=settings)
    ctl = feed_controller(
        builder,
        ctl,
        scenario,
        plan,
        plant=plant,
        settings=settings,
        state=plant_sys.GetOutputPort("state"),
        speed=plant_sys.GetOutputPort("speed"),
    )
    source, tracker, supervisor, commands = ctl.source, ctl.tracker, ctl.supervisor, ctl.commands
    connect_commands(builder, commands, speed, plant_sys)
    c = builder.Connect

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
        sensor_dropout=ctl.sensor_dropout,
        force_log=force_log,
        supervisor=supervisor,
        estimator=ctl.estimator,
        stop_log=log("stop_logger", supervisor.GetOutputPort("stop"), len(STOP_FIELDS), plan.Ts)
        if supervisor is not None
        else None,
    )
    diagram = builder.Build()
    diagram.set_name("loading_cycle")
    return diagram, systems


def check_loop_inputs(scenario, *, controller: str, plant: str, settings: CycleSettings) -> None:
    """The names and the settings of a loop, checked before anything is built: an unknown tracker or
    plant is a :class:`~wl_drake.plugins.UnknownName`, bad settings a :class:`~wl_drake.site.ConfigError`."""
    tracker_class(controller)
    plant_spec(plant)
    validate_tree(settings, source="settings")
    check_settings_for_site(settings, scenario.vehicle)
