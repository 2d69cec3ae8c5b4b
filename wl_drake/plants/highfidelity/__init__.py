"""The high-fidelity plant: parameters, physics and the LeafSystem."""

from wl_drake.plants.highfidelity.plant import (
    ARTICULATION_STEP,
    GRAVITY,
    NUM_STATES,
    TRACTION_STEP,
    DrivetrainParams,
    GroundParams,
    HighFidelityParams,
    HighFidelityState,
    HighFidelityWheelLoader,
    MassParams,
    NoiseParams,
    OpenLoopRun,
    SteeringParams,
    TireParams,
    axle_loads,
    benchmark_commands,
    effective_mass,
    make_highfidelity_plant,
    simulate_open_loop,
    step_responses,
)

__all__ = ["ARTICULATION_STEP", "DrivetrainParams", "GRAVITY", "GroundParams", "HighFidelityParams", "HighFidelityState", "HighFidelityWheelLoader", "MassParams", "NUM_STATES", "NoiseParams", "OpenLoopRun", "SteeringParams", "TRACTION_STEP", "TireParams", "axle_loads", "benchmark_commands", "effective_mass", "make_highfidelity_plant", "simulate_open_loop", "step_responses"]
