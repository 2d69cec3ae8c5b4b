"""The site: scenario dataclasses, the one strict loader of typed configuration, the shipped sites."""

from wl_drake.site.loader import (
                                  SETTINGS_MAX_MAGNITUDE,
                                  ConfigError,
                                  check_document,
                                  load_file,
                                  load_typed,
                                  parse_document,
                                  read_text,
                                  validate_tree,
)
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

__all__ = ["ConfigError", "DEFAULT_SCENARIO", "MAX_MAGNITUDE", "MAX_STEPS", "MIN_POSITIVE", "Obstacle", "PlannerConfig",
           "SCENARIO_DIR", "SETTINGS_MAX_MAGNITUDE", "Scenario", "ScenarioError", "check_document", "default_scenario_path",
           "describe_scenario", "load_file", "load_scenario", "load_typed", "parse_document", "read_text",
           "resolve_scenario", "scenario_from_dict", "shipped_scenarios", "validate_tree"]
