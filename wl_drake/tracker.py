r"""What the three MPC trackers share: error coordinates, the representation switch,
the LeafSystem wrapper with its ports, and run-time fault handling.

Representation switch (paper Sec. 3.2)
--------------------------------------
Each QP uses one state representation, chosen from the sign of the mean planned
speed over the horizon window u*(k..k+N-1): front-axle state ``[x_f, y_f, theta, gamma]``
when the plan drives forward, rear-axle state when it reverses; the input is always
``[v, gdot]``. Tracking the leading axle is what keeps the trailing body on the path:
with the rear axle tracked while driving forward, a steering correction first swings
the rear axle the wrong way and the errors of the front body are not seen.

* At a cusp the window holds both directions; the mean speed picks the side with more
  motion in the window, so the switch happens a few knots before the planned cusp,
  when the window is dominated by the coming direction. Both representations describe
  the same vehicle, so the switch changes only which point the cost pulls to the path.
* At the switch between halves (t = N Ts) the window of half 1 ends at rest at the
  unloading pose (the horizon never looks into half 2); when the mean speed is zero
  the representation of the next moving knot (``direction``) is used.

Run-time faults
---------------
A solve that fails, is inaccurate or returns non-finite numbers is counted with its
status; the tracker then applies the shifted previous solution, padded with the plan's
inputs (the plan's inputs alone when there is none or after N failures in a row), with
the articulation rate braked when holding it would carry |gamma| past gamma_max,
clipped to the input and rate bounds. The command output is always finite.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.model import VehicleParams, rear_to_front, rear_to_front_point
from wl_drake.mpc_settings import MpcSettings
from wl_drake.plan import Plan
from wl_drake.trajectory_source import NominalWindow, PlanPreview


@dataclass
class ErrorFrame:
    """A window expressed in the chosen representation."""

    front: bool
    """True: front-axle representation; False: rear-axle."""
    x_nom: np.ndarray
    """Nominal states in the representation, (N+1, 4); theta unwrapped near the measurement."""
    x_meas: np.ndarray
    """Measured state in the representation, (4,)."""
    x_e0: np.ndarray
    """Initial error x_meas - x_nom[0], heading error wrapped to (-pi, pi]."""
    u_nom: np.ndarray
    """Nominal commands [v_ref*, gdot*] (N, 2); v_ref* = v* without a speed-lag model."""
    u_lin: np.ndarray
    """The plan's inputs [v*, gdot*] (N, 2): the kinematic linearisation point."""
    alpha: float = 0.0
    """Speed-lag factor 1 - exp(-Ts / speed_lag_s); 0 without the lag model."""


def speed_lag_alpha(settings: MpcSettings, Ts: float) -> float:
    """alpha of the speed-lag model (0 when it is off)."""
    return 1.0 - math.exp(-Ts / settings.speed_lag_s) if settings.models_speed_lag else 0.0


def augment(A: np.ndarray, B: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Error dynamics with the speed lag: state [x_e, v_e], input [v_ref_e, gdot_e].

    ``x_e+ = A x_e + B[:, 0] v_e + B[:, 1] gdot_e`` and ``v_e+ = (1 - alpha) v_e + alpha v_ref_e``.
    """
    N = A.shape[0]
    Aa = np.zeros((N, 5, 5))
    Aa[:, :4, :4] = A
    Aa[:, :4, 4] = B[:, :, 0]
    Aa[:, 4, 4] = 1.0 - alpha
    Ba = np.zeros((N, 5, 2))
    Ba[:, :4, 1] = B[:, :, 1]
    Ba[:, 4, 0] = alpha
    return Aa, Ba


class ErrorDynamics:
    """``A_i = I + Ts df/dx``, ``B_i = Ts df/du`` (eq. 9) over K knots, built in place.

    With the speed lag (``alpha > 0``) the state gains the speed and the input is the speed
    command, as in :func:`augment`. ``A`` and ``B`` live side by side in one buffer
    ``[A | B]`` of shape (K, n, n + 2), so that the kinematic ``df/du`` is one view of it
    (its speed column is column n - 1 of ``A`` with the lag, its rate column is column 1
    of ``B``) and the model's Jacobians are written straight into it
    (``jacobians_*(..., out=(dfdx, dfdu))``); the speed row and all structural zeros are
    set once. Use one instance per representation (their sparsity differs).
    """

    def __init__(self, K: int, Ts: float, alpha: float):
        n = 5 if alpha > 0.0 else 4
        self.Ts = Ts
        self._AB = AB = np.zeros((K, n, n + 2))
        self.A, self.B = AB[:, :, :n], AB[:, :, n:]
        self.dfdx = AB[:, :4, :4]
        self.dfdu = AB[:, :4, 4::2] if n == 5 else AB[:, :4, 4:6]
        # The speed row [0 0 0 0 1-alpha | alpha 0] before scaling by Ts (the whole buffer is
        # scaled at once: one contiguous product).
        self._speed_row = np.array([1.0 - alpha, alpha]) / Ts
        self._speed = AB[:, 4, 4:6] if n == 5 else None
        self._diag = np.arange(4)

    def __call__(self, jacobians, x: np.ndarray, u: np.ndarray, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at knots ``x`` (K, 4), ``u`` (K, 2) of ``jacobians`` (``model.jacobians_*``)."""
        jacobians(x, u, p, out=(self.dfdx, self.dfdu))
        if self._speed is not None:
            self._speed[...] = self._speed_row
        self._AB *= self.Ts
        # df/dx has a zero diagonal, so the identity is assigned, not added (the buffer is reused).
        self.dfdx[:, self._diag, self._diag] = 1.0
        return self.A, self.B


def use_front(window: NominalWindow, settings: MpcSettings) -> bool:
    """The representation switch: True for the front-axle state."""
    if settings.representation != "switch":
        return settings.representation == "front"
    sum_v = float(window.u[:, 0].sum())
    if abs(sum_v) > 1e-9 * len(window.u):
        return sum_v > 0.0
    return bool(window.direction[0] > 0)


def _wrap(a: float) -> float:
    """A scalar angle wrapped to (-pi, pi] (:func:`~wl_drake.model.wrap_angle` for floats)."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def error_frame(window: NominalWindow, x_meas_rear: np.ndarray, settings: MpcSettings, p: VehicleParams,
                Ts: float = 0.2, v_meas: float | None = None) -> ErrorFrame:
    front = use_front(window, settings)
    if not front:
        x_meas, x_nom = np.array(x_meas_rear, dtype=float), window.x.copy()
    elif window.x_front is not None:
        x_meas, x_nom = rear_to_front_point(x_meas_rear, p), window.x_front.copy()
    else:
        # The measurement converted with the window: one vectorised call.
        both = rear_to_front(np.vstack([x_meas_rear, window.x]).T, p).T
        x_meas, x_nom = both[0], both[1:]
    # Shift the nominal heading by whole turns so that theta errors are wrapped.
    d = float(x_meas[2] - x_nom[0, 2])
    turns = d - _wrap(d)
    if turns != 0.0:
        x_nom[:, 2] += turns
    alpha = speed_lag_alpha(settings, Ts)
    u = window.u
    if alpha > 0.0:
        if window.u_ref is not None:
            u_nom = window.u_ref
        else:
            u_nom = u.copy()
            u_nom[:-1, 0] += (u[1:, 0] - u[:-1, 0]) / alpha
            u_nom[-1, 0] += (window.u_end[0] - u[-1, 0]) / alpha
        v_star = float(u[0, 0])
        v0 = v_star if v_meas is None or not math.isfinite(v_meas) else float(v_meas)
        x_e0 = np.empty(5)
        x_e0[:4] = x_meas - x_nom[0]
        x_e0[4] = v0 - v_star
    else:
        u_nom, x_e0 = u, x_meas - x_nom[0]
    return ErrorFrame(front, x_nom, x_meas, x_e0, u_nom, u, alpha)


@dataclass
class StepOutcome:
    """What a tracker core returns for one update."""

    u_seq: np.ndarray
    """Absolute input sequence u*(i) + u_e(i), (N, 2), or NaN on failure."""
    success: bool
    status: str
    front: bool


class TrackerCore(ABC):
    """A pure tracking problem: no Context, unit-testable alone."""

    name = "tracker"

    def __init__(self, settings: MpcSettings, vehicle: VehicleParams, Ts: float):
        settings.validate()
        self.settings, self.vehicle, self.Ts = settings, vehicle, Ts

    @abstractmethod
    def step(self, window: NominalWindow, x_meas: np.ndarray, u_last: np.ndarray,
             v_meas: float | None = None) -> StepOutcome:
        """One receding-horizon step from the measured rear-axle state (and speed)."""


@dataclass
class StepRecord:
    t: float
    solve_time_s: float
    success: bool
    status: str
    front: bool
    injected: bool = False
    u: tuple[float, float] = (0.0, 0.0)
    """The command applied from this step on, [v_ref, gdot_cmd]."""


@dataclass
class TrackerStats:
    """Per-step record of a tracker (read by metrics and benchmarks)."""

    records: list[StepRecord] = field(default_factory=list)

    def solve_times(self) -> np.ndarray:
        return np.array([r.solve_time_s for r in self.records])

    def failures(self) -> list[StepRecord]:
        return [r for r in self.records if not r.success and not r.injected]

    def injected_failures(self) -> list[StepRecord]:
        return [r for r in self.records if r.injected]


@dataclass
class FaultInjection:
    """Deterministic fault injection (seeded)."""

    solver_failure_rate: float = 0.0
    """Probability that a step's solve is treated as failed."""
    seed: int = 0


class MpcTracker(LeafSystem):
    """Periodic MPC tracker with the ports every tracker shares.

    Inputs: ``state`` (measured [x_r, y_r, theta, gamma]), ``speed`` (measured, m/s),
    ``plan`` (abstract :class:`~wl_drake.plan.Plan`). Outputs: ``u_cmd`` = [v_ref, gdot_cmd]
    and the same split into ``v_ref`` and ``articulation_rate_cmd``, held between updates.
    Discrete state: ``[u_cmd (2), previous input sequence (2N), has_previous (1)]``.
    """

    def __init__(self, core: TrackerCore, *, faults: FaultInjection | None = None):
        super().__init__()
        self.core = core
        self.stats = TrackerStats()
        self.faults = faults or FaultInjection()
        self._rng = np.random.default_rng(self.faults.seed)
        N = core.settings.horizon
        self._N = N
        self._state_port = self.DeclareVectorInputPort("state", 4)
        self._speed_port = self.DeclareVectorInputPort("speed", 1)
        self._plan_port = self.DeclareAbstractInputPort("plan", AbstractValue.Make(Plan("", "", 0.2, 1, {})))
        self._xd = self.DeclareDiscreteState(BasicVector(np.zeros(2 + 2 * N + 1)))
        self._new_xd = np.ones(2 + 2 * N + 1)  # the update's output buffer; has_previous = 1
        self._preview: PlanPreview | None = None  # the windows of the plan on the input port
        self.DeclarePeriodicDiscreteUpdateEvent(core.Ts, 0.0, self._update)
        self.DeclareVectorOutputPort("u_cmd", 2, self._calc_u, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("v_ref", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[0]),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("articulation_rate_cmd", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[1]),
                                     prerequisites_of_calc={self.xd_ticket()})

    def reset_stats(self) -> None:
        self.stats = TrackerStats()
        self._rng = np.random.default_rng(self.faults.seed)

    def _held(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()[:2]

    def _calc_u(self, context, output):
        output.SetFromVector(self._held(context))

    def _fallback(self, u_last, prev_seq, has_prev, window, gamma_meas) -> np.ndarray:
        """The command sequence after a failed step.

        The previous solution shifted by one step, its free last slot filled with the
        plan's input at that time (so that after N failures in a row the plan's inputs are
        applied, feed-forward); the plan's inputs when there is no previous solution.
        The articulation rate is braked (:meth:`_articulation_guard`), and the sequence is
        clipped to the input (and rate) bounds.
        """
        if has_prev:
            seq = np.vstack([prev_seq[1:], window.u[-1:]])
        else:
            seq = window.u.copy()
        p, Ts = self.core.vehicle, self.core.Ts
        rate_limited = self.core.settings.formulation == "physical"
        if math.isfinite(gamma_meas):
            seq[0, 1] = self._articulation_guard(seq[0, 1], gamma_meas, float(u_last[1]),
                                                 p.gddot_max * Ts if rate_limited else math.inf)
        seq = np.clip(seq, -p.input_max, p.input_max)
        if rate_limited:
            step = p.input_rate_max * Ts
            prev = u_last
            for i in range(len(seq)):
                seq[i] = np.clip(seq[i], prev - step, prev + step)
                prev = seq[i]
        return seq

    def _articulation_guard(self, gdot: float, gamma: float, gdot_last: float, step: float) -> float:
        """The articulation-rate command of a fallback, braked (at the rate bound ``step`` per
        period) when holding ``gdot`` for one period and then braking to rest would carry
        |gamma| past gamma_max."""
        gmax, Ts = self.core.vehicle.gamma_max, self.core.Ts
        sign = 1.0 if gdot > 0 else -1.0
        c = abs(gdot)
        if c == 0.0:
            return gdot
        n = math.floor(c / step) if math.isfinite(step) else 0  # periods to brake to rest
        travel = Ts * (c + n * c - step * n * (n + 1) / 2)
        if sign * gamma + travel <= gmax:
            return gdot
        return sign * max(sign * gdot_last - step, 0.0) if math.isfinite(step) else 0.0

    def _update(self, context, discrete_state):
        t0 = time.perf_counter()
        t = context.get_time()
        xd = context.get_discrete_state(self._xd).get_value()
        N = self._N
        u_last = xd[:2]
        prev_seq = xd[2:2 + 2 * N].reshape(N, 2)
        has_prev = xd[-1] > 0.5
        plan = self._plan_port.Eval(context)
        x_meas = self._state_port.Eval(context)
        if self._preview is None or self._preview.plan is not plan:
            self._preview = PlanPreview(plan, N, self.core.vehicle, speed_lag_alpha(self.core.settings, self.core.Ts))
        window = self._preview.window(t)
        injected = self.faults.solver_failure_rate > 0 and self._rng.random() < self.faults.solver_failure_rate
        if not math.isfinite(x_meas.sum()):  # NaN and inf propagate into the sum
            outcome = StepOutcome(np.full((N, 2), np.nan), False, "non-finite measurement", False)
        elif injected:
            outcome = StepOutcome(np.full((N, 2), np.nan), False, "injected failure", False)
        else:
            try:
                v_meas = float(self._speed_port.Eval(context)[0]) if self._speed_port.HasValue(context) else None
                outcome = self.core.step(window, x_meas, u_last, v_meas)
            except (RuntimeError, ValueError, np.linalg.LinAlgError) as e:  # a solver wrapper error is a failed step
                outcome = StepOutcome(np.full((N, 2), np.nan), False, f"error: {e}", False)
        seq = outcome.u_seq
        ok = outcome.success and math.isfinite(seq.sum())  # NaN and inf propagate into the sum
        if not ok:
            seq = self._fallback(u_last, prev_seq, has_prev, window, float(x_meas[3]))
        new = self._new_xd
        new[:2] = seq[0]
        new[2:-1] = seq.reshape(-1)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(new)
        self.stats.records.append(
            StepRecord(t, time.perf_counter() - t0, bool(ok), outcome.status if not injected else "injected failure",
                       outcome.front, injected, (float(seq[0, 0]), float(seq[0, 1])))
        )


def make_tracker(controller: str, settings: MpcSettings, vehicle: VehicleParams, Ts: float,
                 *, faults: FaultInjection | None = None) -> MpcTracker:
    """The one dispatch point: 'lpv', 'lti' or 'nl' -> an :class:`MpcTracker` named 'tracker'."""
    if controller == "lpv":
        from wl_drake.lpv_mpc import LpvMpc as Core
    elif controller == "lti":
        from wl_drake.lti_mpc import LtiMpc as Core
    elif controller == "nl":
        from wl_drake.nl_mpc import NlMpc as Core
    else:
        raise ValueError(f"controller: must be one of ('lpv', 'lti', 'nl'), got {controller!r}")
    tracker = MpcTracker(Core(settings, vehicle, Ts), faults=faults)
    tracker.set_name("tracker")
    return tracker
