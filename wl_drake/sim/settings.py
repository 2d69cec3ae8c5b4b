r"""The closed-loop loading cycle as one Drake diagram (paper Fig. 3).

::

    PlannedTrajectory --plan--> tracker --v_ref--> SpeedController --traction_cmd--> plant
          |                       ^   \--articulation_rate_cmd--------------------->  |
          |                       |<---------------- state, speed -------------------|
          x_ref --> logger                              true_state, true_speed --> loggers

The tracker ('lpv', 'lti' or 'nl') and the plant ('kinematic' or 'highfidelity') are
swapped by one argument each; all share the same port names. Every parameter lives
in :class:`CycleSettings` (defaults = the paper's values), loadable from YAML.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wl_drake.control import MpcSettings, SpeedControllerParams
from wl_drake.plants.kinematic import (
    LongitudinalParams,
)

PLANTS = ("kinematic", "highfidelity")


@dataclass
class CycleSettings:
    """Everything the closed loop needs besides the scenario and the plan."""

    mpc: MpcSettings = field(default_factory=MpcSettings)
    speed_controller: SpeedControllerParams = field(default_factory=SpeedControllerParams)
    longitudinal: LongitudinalParams = field(default_factory=LongitudinalParams)
    """Point-mass longitudinal model of the kinematic plant."""
    lateral_offset: float = 0.5
    """Initial offset of the rear axle from the loading pose, perpendicular to the rear
    heading, positive to the left (m); the paper uses 0.5 m."""
    heading_offset: float = 0.0
    """Initial heading offset (rad)."""
    log_period: float = 0.05
    """Logging period of the metrics (s); 20 Hz."""
    seed: int = 0
    """Disturbance / noise seed of the high-fidelity plant and of fault injection."""
    inject_solver_failure_rate: float = 0.0
    """Probability that a tracker step is treated as a failed solve (fault injection)."""
    sensor_dropout_rate: float = 0.0
    """Probability that a measurement sample is lost and the last one held (fault injection)."""
    highfidelity: dict = field(default_factory=dict)
    """Overrides of the high-fidelity plant's parameters (field -> value)."""
