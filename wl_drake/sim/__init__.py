"""The closed loop as one Drake diagram and the simulation of a cycle."""

from wl_drake.sim.builder import CycleSystems, build_loading_cycle, initial_state
from wl_drake.sim.plants import build_plant, make_plant, plant_label, plant_names, plant_options, plant_spec
from wl_drake.sim.settings import MAX_OFFSET_M, CycleSettings
from wl_drake.sim.simulate import RunResult, advance, collect_result, simulate_cycle

__all__ = ["CycleSettings", "CycleSystems", "MAX_OFFSET_M", "RunResult", "advance", "build_loading_cycle", "build_plant",
           "collect_result", "initial_state", "make_plant", "plant_label", "plant_names", "plant_options", "plant_spec",
           "simulate_cycle"]


def __getattr__(name: str):
    # PLANTS: the installed plants' names, read from the entry points when first asked for.
    if name == "PLANTS":
        return plant_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
