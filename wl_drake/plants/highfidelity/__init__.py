"""The high-fidelity plant: parameters, pure physics, the LeafSystem and open-loop experiments."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.plants.highfidelity.harness": (
            "ARTICULATION_STEP",
            "TRACTION_STEP",
            "OpenLoopRun",
            "benchmark_commands",
            "simulate_open_loop",
            "step_responses",
        ),
        "wl_drake.plants.highfidelity.params": (
            "GRAVITY",
            "DrivetrainParams",
            "GroundParams",
            "HighFidelityParams",
            "MassParams",
            "NoiseParams",
            "SteeringParams",
            "TireParams",
            "axle_loads",
            "check_against_vehicle",
        ),
        "wl_drake.plants.highfidelity.physics": ("NUM_STATES", "HighFidelityState", "effective_mass"),
        "wl_drake.plants.highfidelity.system": ("HighFidelityWheelLoader", "make_highfidelity_plant"),
    },
)

__all__ = [
    "ARTICULATION_STEP",
    "DrivetrainParams",
    "GRAVITY",
    "GroundParams",
    "HighFidelityParams",
    "HighFidelityState",
    "HighFidelityWheelLoader",
    "MassParams",
    "NUM_STATES",
    "NoiseParams",
    "OpenLoopRun",
    "SteeringParams",
    "TRACTION_STEP",
    "TireParams",
    "axle_loads",
    "benchmark_commands",
    "effective_mass",
    "make_highfidelity_plant",
    "simulate_open_loop",
    "step_responses",
    "check_against_vehicle",
]
