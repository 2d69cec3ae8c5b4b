r"""The tracker LeafSystem every core runs in: its ports, its state, run-time faults.

Run-time faults
---------------
A solve that fails, is inaccurate or returns non-finite numbers is counted with its
status; the tracker then applies the shifted previous solution, padded with the plan's
inputs (the plan's inputs alone when there is none or after N failures in a row), with
the articulation rate braked when holding it would carry |gamma| past gamma_max,
clipped to the input and rate bounds (:mod:`wl_drake.control.fallback`). The command
output is always finite.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.error_frame import speed_lag_alpha
from wl_drake.control.preview import PlanPreview
from wl_drake.planning import Plan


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
