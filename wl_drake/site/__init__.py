"""The site: scenario dataclasses, the one strict loader of typed configuration, the shipped sites."""

from wl_drake.site.config import dataclass_from_mapping, load_dataclass
from wl_drake.site.scenario import (
    DEFAULT_SCENARIO,
    MAX_MAGNITUDE,
    MAX_STEPS,
    MIN_POSITIVE,
    SCENARIO_DIR,
    Obstacle,
    PlannerConfig,
    Scenario,
    ScenarioError,
    default_scenario_path,
    describe_scenario,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    shipped_scenarios,
)

__all__ = ["DEFAULT_SCENARIO", "MAX_MAGNITUDE", "MAX_STEPS", "MIN_POSITIVE", "Obstacle", "PlannerConfig", "SCENARIO_DIR", "Scenario", "ScenarioError", "dataclass_from_mapping", "default_scenario_path", "describe_scenario", "load_dataclass", "load_scenario", "resolve_scenario", "scenario_from_dict", "shipped_scenarios"]
