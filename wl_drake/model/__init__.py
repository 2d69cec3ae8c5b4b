"""The vehicle model: kinematics (eq. 1-3), both state representations, analytic Jacobians, planar geometry.

Imports nothing of the project."""

from wl_drake.model.actuators import ActuatorModel, Channel, expm
from wl_drake.model.geometry import (
    Rectangle,
    footprint_clearance,
    polygon_distance,
    point_signed_distance,
    signed_distance,
    signed_distance_and_gradient,
    signed_distances_and_gradients,
    vehicle_polygons,
)
from wl_drake.model.kinematics import (
    FRONT_STATE_NAMES,
    INPUT_NAMES,
    NU,
    NX,
    STATE_NAMES,
    VehicleParams,
    articulation_for_curvature,
    axle_points,
    circle_radius,
    euler_rollout,
    euler_step,
    f_front,
    f_rear,
    f_rear_batch,
    front_speed,
    front_to_rear,
    jacobians_front,
    jacobians_rear,
    rear_to_front,
    rear_to_front_point,
    wrap_angle,
)
from wl_drake.model.identified import (
    ArticulationModel,
    FitQuality,
    IdentifiedModel,
    PayloadStateModel,
    SpeedLoopModel,
)
from wl_drake.model.longitudinal import LongitudinalParams

__all__ = ["expm", "ActuatorModel", "ArticulationModel", "Channel", "FitQuality", "IdentifiedModel", "PayloadStateModel", "SpeedLoopModel", "FRONT_STATE_NAMES", "INPUT_NAMES", "LongitudinalParams", "NU", "NX", "Rectangle", "STATE_NAMES", "VehicleParams", "articulation_for_curvature", "axle_points", "circle_radius", "euler_rollout", "euler_step", "f_front", "f_rear", "f_rear_batch", "footprint_clearance", "front_speed", "front_to_rear", "jacobians_front", "jacobians_rear", "polygon_distance", "rear_to_front", "rear_to_front_point", "point_signed_distance", "signed_distance", "signed_distance_and_gradient", "signed_distances_and_gradients", "vehicle_polygons", "wrap_angle"]
