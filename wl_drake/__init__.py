"""wl_drake: planning and LPV-MPC tracking of an articulated wheel loader's loading cycle, on Drake.

The user-level API (``import wl_drake as wl``)::

    scenario = wl.load_scenario("default")                  # a shipped site, or a YAML/JSON file
    plan = wl.plan_cycle(scenario)                          # the offline NL-MPC planner (eq. 4)
    settings = wl.CycleSettings(lateral_offset=0.5)         # every parameter, typed
    diagram, systems = wl.build_loading_cycle(scenario, plan, controller="lpv", plant="kinematic",
                                              settings=settings)
    result = wl.simulate_cycle(diagram, systems, scenario, plan, settings)
    metrics = wl.compute_metrics(result, plan, scenario)    # Table 3's mean tracking error, ...

or, in one call, ``result, metrics = wl.run_cycle(scenario, plan, controller=..., plant=..., settings=...)``.

The subpackages are the architecture (docs/architecture.md), each importing only those below it:
``model`` (kinematics, geometry) < ``site`` (scenarios, the strict loader) < ``optim`` <
``planning`` < ``control`` | ``plants`` | ``viz`` < ``sim`` (the diagram, a shift's driver) < ``store``
(files and persistence) < ``analysis`` (metrics, jobs, sweeps, figures) < ``cli``.
"""

from wl_drake.errors import PlanningError, SimulationError, UserError
from wl_drake.lazy import lazy_exports
from wl_drake.version import __version__

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses. The registry's names are read at each read.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.analysis": ("compare", "compute_metrics", "run_cycle", "table3"),
        "wl_drake.control": ("MpcSettings", "SpeedControllerParams", "make_tracker"),
        "wl_drake.planning": ("Plan", "PlannerOptions", "load_plan", "plan_cycle"),
        "wl_drake.plants": ("HighFidelityParams", "make_highfidelity_plant", "make_kinematic_plant"),
        "wl_drake.sim": ("CycleSettings", "RunResult", "build_loading_cycle", "simulate_cycle"),
        "wl_drake.site": ("ConfigError", "Scenario", "load_file", "load_scenario", "shipped_scenarios"),
    },
    computed={
        "CONTROLLERS": ("wl_drake.control.registry", "tracker_names"),
        "PLANTS": ("wl_drake.sim.plants", "plant_names"),
    },
)

__all__ = [
    "ConfigError",
    "CycleSettings",
    "HighFidelityParams",
    "MpcSettings",
    "Plan",
    "PlannerOptions",
    "PlanningError",
    "RunResult",
    "Scenario",
    "SimulationError",
    "SpeedControllerParams",
    "UserError",
    "__version__",
    "build_loading_cycle",
    "compare",
    "compute_metrics",
    "load_file",
    "load_plan",
    "load_scenario",
    "make_highfidelity_plant",
    "make_kinematic_plant",
    "make_tracker",
    "plan_cycle",
    "run_cycle",
    "shipped_scenarios",
    "simulate_cycle",
    "table3",
]
