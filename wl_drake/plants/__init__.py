"""The plants of the closed loop (kinematic, high-fidelity, multibody) behind one interface, and sensor faults."""

from wl_drake.plants.highfidelity import (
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
    check_against_vehicle,
    effective_mass,
    make_highfidelity_plant,
    simulate_open_loop,
    step_responses,
)
from wl_drake.plants.interface import PLANT_INPUT_PORTS, PLANT_OUTPUT_PORTS, Plant, PlantBase, missing_methods
from wl_drake.plants.multibody import MultibodyParams, MultibodyWheelLoader, make_multibody_plant
from wl_drake.plants.kinematic import (
    KinematicDisturbance,
    ArticulatedVehicle,
    KinematicPlant,
    LongitudinalPointMass,
    make_kinematic_plant,
)
from wl_drake.plants.sensors import SensorDropout
from wl_drake.plants.spec import MESHCAT_DRAWINGS, PlantRequest, PlantSpec

__all__ = ["ARTICULATION_STEP", "ArticulatedVehicle", "DrivetrainParams", "GRAVITY", "GroundParams", "HighFidelityParams", "HighFidelityState", "HighFidelityWheelLoader", "KinematicDisturbance", "MultibodyParams", "MultibodyWheelLoader", "make_multibody_plant", "KinematicPlant", "LongitudinalPointMass", "MassParams", "NUM_STATES", "NoiseParams", "OpenLoopRun", "PLANT_INPUT_PORTS", "PLANT_OUTPUT_PORTS", "Plant", "SensorDropout", "SteeringParams", "TRACTION_STEP", "TireParams", "axle_loads", "benchmark_commands", "effective_mass", "make_highfidelity_plant", "make_kinematic_plant", "simulate_open_loop", "step_responses", "check_against_vehicle", "MESHCAT_DRAWINGS", "PlantBase", "PlantRequest",
           "PlantSpec", "missing_methods"]
