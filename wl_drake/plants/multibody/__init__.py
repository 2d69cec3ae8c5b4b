"""The full-dynamics plant: the wheel loader on Drake's MultibodyPlant (bodies, joints, tyre contact)."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.plants.multibody.model": ("WHEEL_NAMES", "MachineModel", "add_wheel_loader"),
        "wl_drake.plants.multibody.params": (
            "CONTACT_APPROXIMATIONS",
            "CONTACT_MODELS",
            "TYRE_MODES",
            "BodyParams",
            "MultibodyParams",
            "ServoParams",
            "TyreParams",
            "WheelParams",
        ),
        "wl_drake.plants.multibody.replay": ("BODY_PATHS", "PAYLOAD_PATH", "TRACE_PATH", "MultibodyReplay"),
        "wl_drake.plants.multibody.rest": (
            "RestPose",
            "check_multibody_against_vehicle",
            "rest_pose",
            "static_axle_loads",
        ),
        "wl_drake.plants.multibody.system": ("MultibodyWheelLoader", "make_multibody_plant"),
    },
)

__all__ = [
    "BODY_PATHS",
    "CONTACT_APPROXIMATIONS",
    "CONTACT_MODELS",
    "TRACE_PATH",
    "TYRE_MODES",
    "WHEEL_NAMES",
    "BodyParams",
    "MachineModel",
    "MultibodyParams",
    "MultibodyReplay",
    "MultibodyWheelLoader",
    "PAYLOAD_PATH",
    "RestPose",
    "ServoParams",
    "TyreParams",
    "WheelParams",
    "add_wheel_loader",
    "make_multibody_plant",
    "rest_pose",
    "static_axle_loads",
    "check_multibody_against_vehicle",
]
