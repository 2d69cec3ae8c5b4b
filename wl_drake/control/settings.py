"""Typed settings of the three MPC trackers (paper Table 2 defaults)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SOLVERS = ("clarabel", "osqp")
NL_SOLVERS = ("snopt", "ipopt")
FORMULATIONS = ("physical", "paper")
REPRESENTATIONS = ("switch", "rear", "front")
LINEARIZATION_POINTS = ("operating", "nominal")


@dataclass
class MpcSettings:
    """Weights, horizon and constraint formulation shared by LPV-, LTI- and NL-MPC.

    Cost convention: the paper writes ``||Q x||_2``; we read it as ``||Q x||^2 = x' Q' Q x``
    (with the paper's diagonal Q, ``x' diag(q_i^2) x``). Measured: ``x' Q x`` instead gave
    about 4x the tracking error at N = 10.
    """

    horizon: int = 10
    """Prediction horizon N (steps of Ts)."""
    Q: tuple[float, float, float, float] = (32.0, 32.0, 24.0, 16.0)
    """State-error weight diag, 8 diag(4, 4, 3, 2) (1/m, 1/m, 1/rad, 1/rad)."""
    R: tuple[float, float] = (0.1, 0.5)
    """Input-correction weight diag (s/m, s/rad)."""
    Qf_factor: float = 10.0
    """Terminal weight Q_f = Qf_factor Q."""
    solver: str = "clarabel"
    """QP solver of LPV-/LTI-MPC: 'clarabel' (default, measured faster here) or 'osqp'."""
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
    default speed controller (kp = 2 1/s), not a value fitted to tracking results; without
    it LPV-MPC fell into a speed limit cycle on the high-fidelity plant (docs/results.md). With a lag the state gains the speed, ``v(i+1) = v(i) +
    alpha (v_ref(i) - v(i))`` with ``alpha = 1 - exp(-Ts / speed_lag_s)``, the measured speed
    is its initial value, and the nominal command is ``v_ref* = v* + (v*(i+1) - v*(i)) / alpha``."""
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
    """IPOPT iteration limit per NL-MPC step."""
    nl_max_time_s: float = 1.0
    """Wall-time limit of one NL-MPC solve (s); exceeding it counts as a failure."""
    clarabel_iterative_refinement: bool = False
    """Clarabel's iterative refinement; off saves ~25 % per solve at no accuracy loss here."""
    osqp_eps: float = 1e-4
    """OSQP absolute/relative tolerance."""

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        if not (isinstance(self.horizon, int) and self.horizon >= 1):
            raise ValueError(f"horizon: must be an integer >= 1, got {self.horizon!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: must be one of {SOLVERS}, got {self.solver!r}")
        if self.nl_solver not in NL_SOLVERS:
            raise ValueError(f"nl_solver: must be one of {NL_SOLVERS}, got {self.nl_solver!r}")
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation: must be one of {FORMULATIONS}, got {self.formulation!r}")
        if self.representation not in REPRESENTATIONS:
            raise ValueError(f"representation: must be one of {REPRESENTATIONS}, got {self.representation!r}")
        if self.lti_linearization not in LINEARIZATION_POINTS:
            raise ValueError(f"lti_linearization: must be one of {LINEARIZATION_POINTS}, got {self.lti_linearization!r}")
        for name in ("Q", "R"):
            w = np.asarray(getattr(self, name), float)
            if not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(f"{name}: weights must be finite and >= 0, got {getattr(self, name)!r}")
        if not (np.isfinite(self.speed_lag_s) and self.speed_lag_s >= 0):
            raise ValueError(f"speed_lag_s: must be finite and >= 0, got {self.speed_lag_s!r}")
        for name in ("Qf_factor", "gamma_slack_quadratic", "gamma_slack_linear", "nl_max_time_s", "osqp_eps"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be finite and > 0, got {v!r}")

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
