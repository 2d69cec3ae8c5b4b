"""Typed settings of the three MPC trackers (paper Table 2 defaults)."""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from wl_drake.model import checks

SOLVERS = ("clarabel", "osqp")
NL_SOLVERS = ("snopt", "ipopt")
FORMULATIONS = ("physical", "paper")
REPRESENTATIONS = ("switch", "rear", "front")
LINEARIZATION_POINTS = ("operating", "nominal")
WEIGHT_PRESETS = ("smooth", "paper")
PREDICTION_MODELS = ("auto", "lag", "none", "identified")
MAX_HORIZON = 200
"""Largest prediction horizon N (steps): 40 s at the paper's Ts; the condensed QP grows as N^2."""
MAX_NL_ITERATIONS = 100_000
"""Largest NL-MPC iteration cap: a guard against a typo, far above the 200 the steps need."""


@dataclass
class QpSettings:
    """LPV-/LTI-MPC's QP solver (``mpc.qp``)."""

    solver: str = "clarabel"
    """'clarabel' (default) or 'osqp' (docs/performance.md compares them)."""
    clarabel_iterative_refinement: bool = False
    """Clarabel's iterative refinement (off by default: docs/performance.md measures the cost)."""
    osqp_eps: float = 1e-4
    """OSQP absolute/relative tolerance (-)."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        checks.one_of(self, "solver", SOLVERS)
        checks.positive(self, "osqp_eps")


@dataclass
class NlSettings:
    """NL-MPC's NLP solver (``mpc.nl``)."""

    solver: str = "snopt"
    """The NLP solver through MathematicalProgram: 'snopt' (default) or 'ipopt'
    (see :mod:`wl_drake.control.nl` for the measured difference)."""
    max_iterations: int = 200
    """Iteration cap of one NL-MPC solve (SNOPT major iterations, IPOPT iterations); a solve that reaches
    it fails. The only limit on a solve: no wall-time limit, so that a step's outcome does not depend on
    the machine's load (docs/performance.md gives the iterations the steps take)."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        checks.one_of(self, "solver", NL_SOLVERS)
        checks.integer_in(self, "max_iterations", 1, MAX_NL_ITERATIONS)


@dataclass
class LtiSettings:
    """LTI-MPC's linearisation (``mpc.lti``)."""

    linearization: str = "operating"
    """Linearisation point: 'operating' (measured state, last applied input) or 'nominal' (the planned
    knot k)."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        checks.one_of(self, "linearization", LINEARIZATION_POINTS)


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
    """Terminal weight Q_f = Qf_factor Q (Table 2: 10), with the paper's weights."""
    Qf_smooth: float = 12.0
    """Terminal weight factor of the 'smooth' preset: Q_f = Qf_smooth Q. The rate and correction weights
    hold each correction back over the horizon; a heavier terminal weight restores the pull towards the
    path at its end. Chosen on the issue-12 grid (docs/results.md: 10, 12, 13, 15, 20 on both sites,
    +-0.5 m, 5 seeds), the smallest value that keeps LPV-MPC's mean error below the paper's 0.12 m in
    every condition with NL-MPC's speed-command variation below 2x the plan's."""
    formulation: str = "physical"
    """'physical': hard input-rate bounds |u(i) - u(i-1)| <= [a_max, gddot_max] Ts;
    'paper': the tracker as printed, input bounds only."""
    gamma_slack_quadratic: float = 1e5
    """Quadratic penalty on the articulation-bound slack (1/rad^2)."""
    gamma_slack_linear: float = 1e4
    """Linear penalty on the articulation-bound slack (1/rad): exact penalty for small violations."""
    prediction_model: str = "auto"
    """The trackers' model of the speed loop and the articulation servo
    (:mod:`wl_drake.control.prediction_model`, :mod:`wl_drake.model.actuators`): 'lag' (a first-order
    lag of ``lag_time_constant_s`` on the speed), 'none' (the paper's: the kinematics driven by the
    commands), 'identified' (the shipped model of the high-fidelity plant, per payload state) or a path to
    a ``model.json`` of ``wl-drake identify``; 'auto' (default): 'identified' on a plant that has a
    shipped identified model, 'lag' otherwise. The same model for all three trackers."""
    lag_time_constant_s: float = 0.5
    """Time constant (s) of the 'lag' prediction model: the design time constant 1/kp of the default
    speed controller (kp = 2 1/s), not a value fitted to tracking results."""
    weights: str = "smooth"
    """'smooth' (default): Table 2's Q, the input-correction weight ``R_smooth`` and the input-rate
    weight ``R_rate``; 'paper': Table 2's Q and R alone (``R_smooth``, ``R_rate`` ignored)."""
    R_smooth: list[float] = field(default_factory=lambda: [0.1, 40.0], metadata={"length": 2})
    """Input-correction weight diag of the 'smooth' preset (s/m, s/rad): Table 2's speed weight, a heavy
    articulation-rate weight, so that corrections leave the servo's rate bound to the plan (measured:
    docs/results.md)."""
    R_rate: list[float] = field(default_factory=lambda: [12.0, 2.0], metadata={"length": 2})
    """Input-rate weight diag (s/m, s/rad): the cost gains ``||R_rate (u(i) - u(i-1))||^2`` with
    u(-1) the command in force (the planner's R_d idea), in all three trackers; used with
    ``weights: smooth``."""
    obstacle_rows: bool = False
    """Soft clearance rows in LPV-/LTI-MPC (:mod:`wl_drake.control.linear_qp`): the signed distances of
    :attr:`obstacle_rows_model` (rear axle, joint and front axle, or the machine's outline) to each
    obstacle, linearised about the plan, kept above :meth:`rows_margin` (rows that cannot come within
    the margin over the horizon are dropped);
    NL-MPC keeps the same distances in their nonlinear form (:mod:`wl_drake.control.nl_clearance`).
    Off by default until their cost per step is brought down and their sweeps are measured
    (docs/safety.md)."""
    obstacle_margin: float = 0.6
    """Clearance (m) the rows keep; below the planner's safety distance (1.0 m on the shipped
    sites), so that on the plan the rows are inactive."""
    obstacle_rows_model: str = "points"
    """What the rows keep from the obstacles: 'points', the rear axle, joint and front axle by
    ``obstacle_margin``; 'outline', the machine's frames (and the bucket from the obstacles it may not
    enter) by ``outline_obstacle_margin``, as the planner's and the supervisor's outline
    (:func:`~wl_drake.optim.machine_clearances`)."""
    outline_obstacle_margin: float = 0.3
    """Clearance (m) the outline's rows keep: below the planner's ``outline_safety_distance`` (0.5 m on
    the shipped sites), so that on the plan they are inactive, and above the supervisor's stop margin
    (0.15 m), so that they bend the machine away before it must stop."""

    def rows_margin(self) -> float:
        """The clearance (m) the rows of :attr:`obstacle_rows_model` keep."""
        return self.outline_obstacle_margin if self.obstacle_rows_model == "outline" else self.obstacle_margin

    obstacle_slack_quadratic: float = 1e5
    """Quadratic penalty on the clearance slack (1/m^2)."""
    obstacle_slack_linear: float = 1e4
    """Linear penalty on the clearance slack (1/m): exact penalty for small violations."""
    representation: str = "switch"
    """'switch' (paper Sec. 3.2: front-axle state driving forward, rear-axle reversing),
    or 'rear' / 'front' only, for experiments."""
    qp: QpSettings = field(default_factory=QpSettings)
    """LPV-/LTI-MPC's QP solver and its options."""
    nl: NlSettings = field(default_factory=NlSettings)
    """NL-MPC's NLP solver and its iteration cap."""
    lti: LtiSettings = field(default_factory=LtiSettings)
    """LTI-MPC's linearisation point."""

    MOVED_FIELDS: ClassVar[dict[str, str]] = {
        "solver": "qp.solver",
        "clarabel_iterative_refinement": "qp.clarabel_iterative_refinement",
        "osqp_eps": "qp.osqp_eps",
        "nl_solver": "nl.solver",
        "nl_max_iterations": "nl.max_iterations",
        "lti_linearization": "lti.linearization",
    }
    """Fields of the former flat MpcSettings (issue 24) -> their place now, relative to ``mpc``: the loader
    names the new place when a settings file still uses an old key."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field (the groups validate their own; the loader calls
        them first, a direct call here checks them too)."""
        for name in ("qp", "nl", "lti"):
            try:
                getattr(self, name).validate()
            except ValueError as e:
                raise ValueError(f"{name}.{e}") from None
        checks.integer_in(self, "horizon", 1, MAX_HORIZON)
        checks.one_of(self, "formulation", FORMULATIONS)
        checks.one_of(self, "representation", REPRESENTATIONS)
        for name, n in (("Q", 4), ("R", 2), ("R_smooth", 2), ("R_rate", 2)):
            checks.length(self, name, n)
            w = np.asarray(getattr(self, name), float)
            if not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(f"{name}: weights must be finite and >= 0, got {getattr(self, name)!r}")
        checks.one_of(self, "weights", WEIGHT_PRESETS)
        if self.prediction_model not in PREDICTION_MODELS and not self.prediction_model.endswith(".json"):
            raise ValueError(
                f"prediction_model: must be one of {', '.join(PREDICTION_MODELS)} or a path to a "
                f"model.json, got {self.prediction_model!r}"
            )
        checks.nonnegative(self, "lag_time_constant_s", "obstacle_margin", "outline_obstacle_margin")
        checks.one_of(self, "obstacle_rows_model", ("points", "outline"))
        checks.positive(
            self,
            "Qf_factor",
            "Qf_smooth",
            "gamma_slack_quadratic",
            "gamma_slack_linear",
            "obstacle_slack_quadratic",
            "obstacle_slack_linear",
        )

    def state_weight(self, m: int = 0) -> np.ndarray:
        """diag of Q' Q, with zeros on the m actuator states (Q stays the paper's)."""
        return np.append(np.asarray(self.Q, float) ** 2, np.zeros(m))

    def terminal_weight(self, m: int = 0) -> np.ndarray:
        """diag of Q_f' Q_f (Q_f = Qf_smooth Q with the smooth weights, Qf_factor Q with the paper's)."""
        factor = self.Qf_smooth if self.weights == "smooth" else self.Qf_factor
        return factor**2 * self.state_weight(m)

    @property
    def input_weight(self) -> np.ndarray:
        """diag of R' R (R_smooth with the smooth weights)."""
        return np.asarray(self.R_smooth if self.weights == "smooth" else self.R, float) ** 2

    @property
    def rate_weight(self) -> np.ndarray:
        """diag of R_rate' R_rate (zero with the paper's weights)."""
        return np.asarray(self.R_rate, float) ** 2 if self.weights == "smooth" else np.zeros(2)
