"""The plants of the closed loop (kinematic, high-fidelity, multibody) behind one interface, and sensor faults."""

from wl_drake.lazy import lazy_exports

# The names passed on from the subpackages repeat their own lists, on purpose: listing them here keeps
# reading a name from importing every subpackage (and matplotlib with the figures).
# pylint: disable=duplicate-code

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.plants.highfidelity": (
            "ARTICULATION_STEP",
            "GRAVITY",
            "NUM_STATES",
            "TRACTION_STEP",
            "DrivetrainParams",
            "GroundParams",
            "HighFidelityParams",
            "HighFidelityState",
            "HighFidelityWheelLoader",
            "MassParams",
            "NoiseParams",
            "OpenLoopRun",
            "SteeringParams",
            "TireParams",
            "axle_loads",
            "benchmark_commands",
            "check_against_vehicle",
            "effective_mass",
            "make_highfidelity_plant",
            "simulate_open_loop",
            "step_responses",
        ),
        "wl_drake.plants.interface": (
            "PLANT_INPUT_PORTS",
            "PLANT_OUTPUT_PORTS",
            "Plant",
            "PlantBase",
            "missing_methods",
        ),
        "wl_drake.plants.multibody": (
            "MultibodyParams",
            "MultibodyWheelLoader",
            "check_multibody_against_vehicle",
            "make_multibody_plant",
        ),
        "wl_drake.plants.kinematic": (
            "KinematicDisturbance",
            "ArticulatedVehicle",
            "KinematicPlant",
            "LongitudinalPointMass",
            "make_kinematic_plant",
        ),
        "wl_drake.plants.sensors": ("SensorDropout",),
        "wl_drake.plants.spec": ("PlantRequest", "PlantSpec"),
    },
)

__all__ = [
    "ARTICULATION_STEP",
    "ArticulatedVehicle",
    "DrivetrainParams",
    "GRAVITY",
    "GroundParams",
    "HighFidelityParams",
    "HighFidelityState",
    "HighFidelityWheelLoader",
    "KinematicDisturbance",
    "MultibodyParams",
    "MultibodyWheelLoader",
    "make_multibody_plant",
    "KinematicPlant",
    "LongitudinalPointMass",
    "MassParams",
    "NUM_STATES",
    "NoiseParams",
    "OpenLoopRun",
    "PLANT_INPUT_PORTS",
    "PLANT_OUTPUT_PORTS",
    "Plant",
    "SensorDropout",
    "SteeringParams",
    "TRACTION_STEP",
    "TireParams",
    "axle_loads",
    "benchmark_commands",
    "effective_mass",
    "make_highfidelity_plant",
    "make_kinematic_plant",
    "simulate_open_loop",
    "step_responses",
    "check_against_vehicle",
    "PlantBase",
    "PlantRequest",
    "PlantSpec",
    "missing_methods",
    "check_multibody_against_vehicle",
]
