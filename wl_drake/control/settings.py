"""Typed settings of the three MPC trackers (paper Table 2 defaults)."""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.
from dataclasses import dataclass, field

import numpy as np

from wl_drake.model import checks

SOLVERS = ("clarabel", "osqp")
NL_SOLVERS = ("snopt", "ipopt")
FORMULATIONS = ("physical", "paper")
REPRESENTATIONS = ("switch", "rear", "front")
LINEARIZATION_POINTS = ("operating", "nominal")
MAX_HORIZON = 200
"""Largest prediction horizon N (steps): 40 s at the paper's Ts; the condensed QP grows as N^2."""


@dataclass
class MpcSettings:
    """Weights, horizon and constraint formulation shared by LPV-, LTI- and NL-MPC.

    Cost convention: the paper writes ``||Q x||_2``; we read it as ``||Q x||^2 = x' Q' Q x``
    (with the paper's diagonal Q, ``x' diag(q_i^2) x``); docs/results.md compares the readings.
    """

    horizon: int = 10
    """Prediction horizon N (steps of Ts)."""
    Q: list[float] = field(default_factory=lambda: [32.0, 32.0, 24.0, 16.0], metadata={"length": 4})
    """State-error weight diag, 8 diag(4, 4, 3, 2) (1/m, 1/m, 1/rad, 1/rad)."""
    R: list[float] = field(default_factory=lambda: [0.1, 0.5], metadata={"length": 2})
    """Input-correction weight diag (s/m, s/rad)."""
    Qf_factor: float = 10.0
    """Terminal weight Q_f = Qf_factor Q."""
    solver: str = "clarabel"
    """QP solver of LPV-/LTI-MPC: 'clarabel' (default) or 'osqp' (docs/performance.md compares them)."""
    formulation: str = "physical"
    """'physical': hard input-rate bounds |u(i) - u(i-1)| <= [a_max, gddot_max] Ts;
    'paper': the tracker as printed, input bounds only."""
    gamma_slack_quadratic: float = 1e5
    """Quadratic penalty on the articulation-bound slack (1/rad^2)."""
    gamma_slack_linear: float = 1e4
    """Linear penalty on the articulation-bound slack (1/rad): exact penalty for small violations."""
    speed_lag_s: float = 0.5
    """Time constant (s) of a first-order lag from the speed command v_ref to the vehicle's
    speed, modelled in the prediction of all three trackers alike; 0 gives the paper's model
    (speed follows v_ref at once). The default is the design time constant 1/kp of the
    default speed controller (kp = 2 1/s), not a value fitted to tracking results
    (docs/results.md shows the loop without it). With a lag the state gains the speed,
    ``v(i+1) = v(i) + alpha (v_ref(i) - v(i))`` with ``alpha = 1 - exp(-Ts / speed_lag_s)``,
    the measured speed is its initial value, and the nominal command is
    ``v_ref* = v* + (v*(i+1) - v*(i)) / alpha``."""
    obstacle_rows: bool = False
    """Soft clearance rows in LPV-/LTI-MPC (:mod:`wl_drake.control.linear_qp`): the signed distance of
    rear axle, joint and front axle to each obstacle, linearised about the plan, kept above
    ``obstacle_margin`` (rows that cannot come within the margin over the horizon are dropped).
    Off by default until their cost per step is brought down and their sweeps are measured
    (docs/safety.md); NL-MPC has no rows yet."""
    obstacle_margin: float = 0.6
    """Clearance (m) the rows keep; below the planner's safety distance (1.0 m on the shipped
    sites), so that on the plan the rows are inactive."""
    obstacle_slack_quadratic: float = 1e5
    """Quadratic penalty on the clearance slack (1/m^2)."""
    obstacle_slack_linear: float = 1e4
    """Linear penalty on the clearance slack (1/m): exact penalty for small violations."""
    representation: str = "switch"
    """'switch' (paper Sec. 3.2: front-axle state driving forward, rear-axle reversing),
    or 'rear' / 'front' only, for experiments."""
    lti_linearization: str = "operating"
    """LTI-MPC linearisation point: 'operating' (measured state, last applied input) or
    'nominal' (the planned knot k)."""
    nl_solver: str = "snopt"
    """NL-MPC's NLP solver through MathematicalProgram: 'snopt' (default) or 'ipopt'
    (see :mod:`wl_drake.control.nl` for the measured difference)."""
    nl_max_iterations: int = 200
    """Iteration limit of one NL-MPC solve (SNOPT major iterations, IPOPT iterations)."""
    nl_max_time_s: float = 1.0
    """Wall-time limit of one NL-MPC solve (s); exceeding it counts as a failure."""
    clarabel_iterative_refinement: bool = False
    """Clarabel's iterative refinement (off by default: docs/performance.md measures the cost)."""
    osqp_eps: float = 1e-4
    """OSQP absolute/relative tolerance."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        checks.integer_in(self, "horizon", 1, MAX_HORIZON)
        checks.one_of(self, "solver", SOLVERS)
        checks.one_of(self, "nl_solver", NL_SOLVERS)
        checks.one_of(self, "formulation", FORMULATIONS)
        checks.one_of(self, "representation", REPRESENTATIONS)
        checks.one_of(self, "lti_linearization", LINEARIZATION_POINTS)
        for name, n in (("Q", 4), ("R", 2)):
            checks.length(self, name, n)
            w = np.asarray(getattr(self, name), float)
            if not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(f"{name}: weights must be finite and >= 0, got {getattr(self, name)!r}")
        checks.nonnegative(self, "speed_lag_s", "obstacle_margin")
        checks.positive(self, "Qf_factor", "gamma_slack_quadratic", "gamma_slack_linear",
                        "obstacle_slack_quadratic", "obstacle_slack_linear", "nl_max_time_s", "osqp_eps")
        checks.integer_in(self, "nl_max_iterations", 1, 100_000)

    @property
    def models_speed_lag(self) -> bool:
        return self.speed_lag_s > 0.0

    @property
    def state_dim(self) -> int:
        """4, or 5 with the modelled speed lag (the speed is then a state)."""
        return 5 if self.models_speed_lag else 4

    @property
    def state_weight(self) -> np.ndarray:
        """diag of Q' Q (zero on the speed state of the lag model: Q stays the paper's)."""
        w = np.asarray(self.Q, float) ** 2
        return np.append(w, 0.0) if self.models_speed_lag else w

    @property
    def terminal_weight(self) -> np.ndarray:
        """diag of Q_f' Q_f."""
        return self.Qf_factor**2 * self.state_weight

    @property
    def input_weight(self) -> np.ndarray:
        """diag of R' R."""
        return np.asarray(self.R, float) ** 2
