"""The trackers (LPV-, LTI-, NL-MPC), what they share, the tracker LeafSystem, the speed controller.

* :mod:`~wl_drake.control.settings`: :class:`MpcSettings` (paper Table 2).
* :mod:`~wl_drake.control.preview`, :mod:`~wl_drake.control.replanner`,
  :mod:`~wl_drake.control.replan_policy`: the plan's windows, the LeafSystem that serves the plan in
  force, and the pure replanning policy it asks.
* :mod:`~wl_drake.control.error_frame`: the representation switch and the error dynamics (eq. 6-9).
* :mod:`~wl_drake.control.linear_qp`, :mod:`~wl_drake.control.condenser`,
  :mod:`~wl_drake.control.clearance_rows`: the condensed QP (eq. 10), with soft clearance rows, of
  :mod:`~wl_drake.control.lpv`
  and :mod:`~wl_drake.control.lti`; :mod:`~wl_drake.control.nl`: NL-MPC.
* :mod:`~wl_drake.control.core`, :mod:`~wl_drake.control.tracker`, :mod:`~wl_drake.control.fallback`:
  the core contract, the tracker LeafSystem, the fallback after a failed step.
* :mod:`~wl_drake.control.prediction_model`, :mod:`~wl_drake.control.disturbance`,
  :mod:`~wl_drake.control.estimator`: what the trackers predict with (actuator model per payload
  state, estimated disturbances) and the disturbance estimator.
* :mod:`~wl_drake.control.supervisor`: the safety supervisor between the tracker and the plant.
* :mod:`~wl_drake.control.registry`: names -> cores (entry points, :mod:`wl_drake.plugins`); :mod:`~wl_drake.control.speed_controller`.
"""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses. The registry's names are read at each read.
__getattr__, __dir__ = lazy_exports(__name__, {
    "wl_drake.control.clearance_rows": ("clearance_rows", "input_reach"),
    "wl_drake.control.condenser": ("Condenser",),
    "wl_drake.control.core": ("StepOutcome", "TrackerCore"),
    "wl_drake.control.error_frame": ("ErrorDynamics", "ErrorFrame", "error_frame", "use_front"),
    "wl_drake.control.estimator": ("ESTIMATORS", "DisturbanceEstimator", "EstimatorSettings"),
    "wl_drake.control.disturbance": ("DISTURBANCE_NAMES", "affine_terms"),
    "wl_drake.control.prediction_model": ("MULTIBODY_MODEL", "SHIPPED_MODEL", "actuator_models", "load_model",
                                          "resolved_prediction_model", "shipped_model"),
    "wl_drake.control.fallback": ("articulation_guard", "fallback_sequence"),
    "wl_drake.control.linear_mpc": ("LinearMpc",),
    "wl_drake.control.linear_qp": ("LinearMpcQp", "QpSolution"),
    "wl_drake.control.lpv": ("LpvMpc",),
    "wl_drake.control.lti": ("LtiMpc",),
    "wl_drake.control.nl": ("NlMpc",),
    "wl_drake.control.preview": ("NominalWindow", "PlanPreview", "locate", "nominal_window", "reference_at"),
    "wl_drake.control.replan_policy": ("REPLAN_POLICIES", "Decision", "Measurement", "ReplanPolicy", "ReplanRecord",
                                       "ReplanSettings", "SourceState", "replan"),
    "wl_drake.control.replanner": ("PlanSource",),
    "wl_drake.control.registry": ("CORES", "LABELS", "PAPER_ORDER", "checked_trackers", "controller_label",
                                  "default_comparison", "make_tracker", "ordered", "tracker_class", "tracker_names",
                                  "tracker_options"),
    "wl_drake.control.settings": ("FORMULATIONS", "LINEARIZATION_POINTS", "NL_SOLVERS", "REPRESENTATIONS", "SOLVERS",
                                  "WEIGHT_PRESETS", "PREDICTION_MODELS", "MpcSettings"),
    "wl_drake.control.speed_controller": ("SpeedController", "SpeedControllerParams"),
    "wl_drake.control.supervisor": ("STOP_FIELDS", "STOP_REASONS", "SafeStop", "SafetySupervisor",
                                    "SupervisorSettings", "predicted_clearance"),
    "wl_drake.control.tracker": ("STEP_INFO_FIELDS", "STEP_STATUSES", "FaultInjection", "MpcTracker", "StepRecord",
                                 "step_records"),
}, computed={"CONTROLLERS": ("wl_drake.control.registry", "tracker_names")})

__all__ = ["CORES", "Condenser", "ErrorDynamics", "ErrorFrame", "FORMULATIONS", "FaultInjection", "clearance_rows", "input_reach",
           "LABELS", "LINEARIZATION_POINTS", "LinearMpc", "LinearMpcQp", "LpvMpc", "LtiMpc", "MpcSettings",
           "MpcTracker", "NL_SOLVERS", "NlMpc", "NominalWindow", "PAPER_ORDER", "PlanPreview", "PlanSource", "REPLAN_POLICIES", "ReplanRecord", "ReplanSettings",
           "Decision", "Measurement", "ReplanPolicy", "SourceState", "replan",
           "Decision", "Measurement", "ReplanPolicy", "SourceState", "replan",
           "QpSolution", "REPRESENTATIONS", "SOLVERS", "STEP_INFO_FIELDS", "STEP_STATUSES", "SpeedController",
           "SafeStop", "SafetySupervisor", "STOP_FIELDS", "STOP_REASONS", "SpeedControllerParams", "StepOutcome",
           "SupervisorSettings", "predicted_clearance", "StepRecord", "TrackerCore", "articulation_guard",
           "controller_label", "error_frame", "fallback_sequence", "locate", "make_tracker", "nominal_window",
           "ordered", "reference_at", "step_records", "use_front", "ESTIMATORS", "DisturbanceEstimator",
           "EstimatorSettings", "DISTURBANCE_NAMES", "affine_terms", "SHIPPED_MODEL", "actuator_models", "load_model",
           "resolved_prediction_model", "shipped_model", "WEIGHT_PRESETS", "PREDICTION_MODELS", "MULTIBODY_MODEL",
           "checked_trackers", "default_comparison", "tracker_class", "tracker_names", "tracker_options"]
