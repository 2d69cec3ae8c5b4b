"""The high-fidelity plant: parameters, pure physics, the LeafSystem and open-loop experiments."""

from wl_drake.plants.highfidelity.harness import (
    ARTICULATION_STEP,
    TRACTION_STEP,
    OpenLoopRun,
    benchmark_commands,
    simulate_open_loop,
    step_responses,
)
from wl_drake.plants.highfidelity.params import (
    GRAVITY,
    DrivetrainParams,
    GroundParams,
    HighFidelityParams,
    MassParams,
    NoiseParams,
    SteeringParams,
    TireParams,
    axle_loads,
    check_against_vehicle,
)
from wl_drake.plants.highfidelity.physics import (
    NUM_STATES,
    HighFidelityState,
    effective_mass,
)
from wl_drake.plants.highfidelity.system import (
    HighFidelityWheelLoader,
    make_highfidelity_plant,
)

__all__ = ["ARTICULATION_STEP", "DrivetrainParams", "GRAVITY", "GroundParams", "HighFidelityParams", "HighFidelityState", "HighFidelityWheelLoader", "MassParams", "NUM_STATES", "NoiseParams", "OpenLoopRun", "SteeringParams", "TRACTION_STEP", "TireParams", "axle_loads", "benchmark_commands", "effective_mass", "make_highfidelity_plant", "simulate_open_loop", "step_responses", "check_against_vehicle"]
