"""The closed loop as one Drake diagram and the simulation of a cycle."""

from wl_drake.sim.builder import (
    CycleSystems,
    build_loading_cycle,
    initial_state,
    make_plant,
)
from wl_drake.sim.settings import MAX_OFFSET_M, PLANTS, CycleSettings
from wl_drake.sim.simulate import RunResult, advance, collect_result, simulate_cycle

__all__ = ["CycleSettings", "CycleSystems", "MAX_OFFSET_M", "PLANTS", "RunResult", "advance", "build_loading_cycle", "collect_result", "initial_state", "make_plant", "simulate_cycle"]
