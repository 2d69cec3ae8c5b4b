"""The trackers (LPV-, LTI-, NL-MPC), what they share, the tracker LeafSystem, the speed controller."""

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.error_frame import (
    ErrorDynamics,
    ErrorFrame,
    augment,
    error_frame,
    speed_lag_alpha,
    use_front,
)
from wl_drake.control.linear_qp import Condenser, LinearMpc, LinearMpcQp, QpSolution
from wl_drake.control.lpv import LpvMpc
from wl_drake.control.lti import LtiMpc
from wl_drake.control.nl import NlMpc
from wl_drake.control.preview import (
    NominalWindow,
    PlanPreview,
    locate,
    nominal_window,
    reference_at,
)
from wl_drake.control.reference import PlannedTrajectory
from wl_drake.control.registry import (
    CONTROLLERS,
    CORES,
    LABELS,
    PAPER_ORDER,
    controller_label,
    make_tracker,
    ordered,
)
from wl_drake.control.settings import (
    FORMULATIONS,
    LINEARIZATION_POINTS,
    NL_SOLVERS,
    REPRESENTATIONS,
    SOLVERS,
    MpcSettings,
)
from wl_drake.control.speed_controller import SpeedController, SpeedControllerParams
from wl_drake.control.tracker import (
    FaultInjection,
    MpcTracker,
    StepRecord,
    TrackerStats,
)

__all__ = ["CONTROLLERS", "CORES", "Condenser", "ErrorDynamics", "ErrorFrame", "FORMULATIONS", "FaultInjection", "LABELS", "LINEARIZATION_POINTS", "LinearMpc", "LinearMpcQp", "LpvMpc", "LtiMpc", "MpcSettings", "MpcTracker", "NL_SOLVERS", "NlMpc", "NominalWindow", "PAPER_ORDER", "PlanPreview", "PlannedTrajectory", "QpSolution", "REPRESENTATIONS", "SOLVERS", "SpeedController", "SpeedControllerParams", "StepOutcome", "StepRecord", "TrackerCore", "TrackerStats", "augment", "controller_label", "error_frame", "locate", "make_tracker", "nominal_window", "ordered", "reference_at", "speed_lag_alpha", "use_front"]
