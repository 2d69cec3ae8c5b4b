r"""The tracker LeafSystem every core runs in: its ports, its state, run-time faults.

Every tracker (LPV-, LTI-, NL-MPC) runs in one :class:`MpcTracker`: a periodic discrete update
at the plan's Ts (paper Fig. 3) calls the core's pure ``step`` and holds the first input.

Everything that evolves during a run lives in the Context (a Simulator re-initialised on the
same context reproduces the run; two diagrams share nothing):

* discrete state ``command``: ``[u_cmd (2), input sequence of the last step (2N),
  has_sequence (1), last_step_solved (1)]``; the sequence is the fallback's shift source and,
  when the last step solved, NL-MPC's warm start;
* discrete state ``step``: the record of the latest step (:class:`StepRecord`), published on the
  output port ``step_info`` so that a logger keeps the history;
* a cache entry: the plan's preview windows (:class:`~wl_drake.control.preview.PlanPreview`),
  recomputed only when the plan on the input port changes.

The wall time of each update is data about the machine, not about the run, so it is not in the
Context (two runs from one context agree exactly, whatever the load): the tracker keeps it on a
side log keyed by the step's time (:meth:`MpcTracker.step_wall_times`), and no rule reads it.

Run-time faults
---------------
A solve that fails, is inaccurate or returns non-finite numbers is counted with its status; the
tracker then applies :func:`~wl_drake.control.fallback.fallback_sequence`. Injected failures
(fault injection) are drawn per step index from a seeded stream, so a run is repeatable. The
command output is always finite.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.solvers import SolutionResult
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from wl_drake.control.core import StepOutcome, TrackerCore
from wl_drake.control.fallback import fallback_sequence
from wl_drake.control.preview import PlanPreview
from wl_drake.errors import raise_if_interrupted

STEP_STATUSES = (
    "Success",
    "injected failure",
    "non-finite measurement",
    "non-finite solution",
    "solver error",
) + tuple(r.name for r in SolutionResult.__members__.values())
"""Every status a step may end with: the tracker's own, then Drake's ``SolutionResult`` names."""
_STATUS_CODE = {name: float(i) for i, name in enumerate(STEP_STATUSES)}
STEP_INFO_FIELDS = ("t", "success", "status", "front", "injected", "v_ref", "gdot_cmd")
"""The entries of the ``step_info`` output (status as an index into :data:`STEP_STATUSES`)."""


@dataclass
class StepRecord:
    """One tracker step, as the ``step_info`` port publishes it."""

    t: float
    """Time of the step (s)."""
    success: bool
    status: str
    """One of :data:`STEP_STATUSES`."""
    front: bool
    """The front-axle representation was used."""
    injected: bool = False
    """The failure was injected (fault injection), not the solver's."""
    u: tuple[float, float] = (0.0, 0.0)
    """The command applied from this step on, [v_ref, gdot_cmd]."""

    @staticmethod
    def from_vector(v) -> StepRecord:
        t, ok, status, front, injected, v_ref, gdot = (float(x) for x in v)
        return StepRecord(t, ok > 0.5, STEP_STATUSES[int(status)], front > 0.5, injected > 0.5, (v_ref, gdot))


def step_records(log) -> list[StepRecord]:
    """The steps of a run from a ``VectorLog`` of ``step_info`` logged at the tracker period.

    A logger publishes before the update of its instant, so sample k holds step k - 1; sample 0
    is the state before the first step and is dropped.
    """
    return [StepRecord.from_vector(col) for col in log.data().T[1:]]


@dataclass
class FaultInjection:
    """Deterministic fault injection (seeded)."""

    solver_failure_rate: float = 0.0
    """Probability that a step's solve is treated as failed."""
    seed: int = 0

    def __post_init__(self):
        self._uniforms = np.empty(0)

    def injected(self, step: int) -> bool:
        """Whether step ``step`` (0, 1, ...) fails by injection.

        The draws are ``default_rng(seed).random()`` in step order, a pure function of
        (seed, step); the prefix drawn so far is memoised (grown by doubling), which is not
        run state: any context, any order of steps gets the same answer.
        """
        if self.solver_failure_rate <= 0.0:
            return False
        if step >= len(self._uniforms):
            self._uniforms = np.random.default_rng(self.seed).random(max(2 * step + 1, 256))
        return bool(self._uniforms[step] < self.solver_failure_rate)


class MpcTracker(LeafSystem):
    """Periodic MPC tracker with the ports every tracker shares.

    Inputs: ``state`` (measured [x_r, y_r, theta, gamma]), ``speed`` (measured, m/s),
    ``plan`` (abstract :class:`~wl_drake.planning.Plan`), optionally ``estimate`` (a
    :class:`~wl_drake.control.estimator.DisturbanceEstimator`'s) and ``obstacles`` (the rectangles of the
    site in force, a plan source's: the window's :attr:`~wl_drake.control.preview.NominalWindow.obstacles`
    for the core's clearance rows; unconnected, the core keeps the ones it was built with). Outputs:
    ``u_cmd`` = [v_ref, gdot_cmd] and the same split into ``v_ref`` and ``articulation_rate_cmd``, held
    between updates, and ``step_info`` (:data:`STEP_INFO_FIELDS` of the latest step).
    """

    def __init__(self, core: TrackerCore, *, faults: FaultInjection | None = None):
        super().__init__()
        self.core = core
        self.faults = faults or FaultInjection()
        self._wall_times: dict[float, float] = {}
        """Side log, outside the Context: step time (s) -> wall time of its update (s)."""
        N = self._N = core.settings.horizon
        self._state_port = self.DeclareVectorInputPort("state", 4)
        self._speed_port = self.DeclareVectorInputPort("speed", 1)
        # The port carries a Plan; the model value only fixes the Python value type.
        self._plan_port = self.DeclareAbstractInputPort("plan", AbstractValue.Make(object()))
        self._command = self.DeclareDiscreteState(BasicVector(np.zeros(2 + 2 * N + 2)))
        self._step = self.DeclareDiscreteState(BasicVector(np.zeros(len(STEP_INFO_FIELDS))))
        # Optional: a disturbance estimator's actuator states and disturbances (unconnected: none).
        self._estimate_port = self.DeclareVectorInputPort("estimate", core.estimate_dim)
        # Optional: the site in force (a shift moves the truck every cycle; unconnected: the core's own).
        self._obstacles_port = self.DeclareAbstractInputPort("obstacles", AbstractValue.Make([]))
        self._preview = self.DeclareCacheEntry(
            "plan preview",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()), calc=self._calc_preview),
            {self.input_port_ticket(self._plan_port.get_index())},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(core.Ts, 0.0, self._update)
        held = {self.discrete_state_ticket(self._command)}
        self.DeclareVectorOutputPort(
            "u_cmd", 2, lambda c, o: o.SetFromVector(self._held(c)), prerequisites_of_calc=held
        )
        self.DeclareVectorOutputPort(
            "v_ref", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[0]), prerequisites_of_calc=held
        )
        self.DeclareVectorOutputPort(
            "articulation_rate_cmd", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[1]), prerequisites_of_calc=held
        )
        self.DeclareStateOutputPort("step_info", self._step)

    def _calc_preview(self, context, out) -> None:
        # A replanning source rewrites its state at every period, which invalidates this entry though the
        # plan in force is mostly the same (a copy): rebuilding the preview then cost ~75 ms a step.
        plan = self._plan_port.Eval(context)
        previous = out.get_value()
        if isinstance(previous, PlanPreview) and previous.previews(plan):
            return
        core = self.core
        out.set_value(PlanPreview(plan, self._N, core.vehicle, core.actuators))

    def _held(self, context) -> np.ndarray:
        return context.get_discrete_state(self._command).get_value()[:2]

    def last_step(self, state) -> StepRecord:
        """The latest step's record, from a context or from the DiscreteValues of an update."""
        values = state.get_discrete_state() if isinstance(state, Context) else state
        return StepRecord.from_vector(values.get_vector(int(self._step)).get_value())

    def step_wall_times(self, step_t) -> np.ndarray:
        """Wall time (s) of the update at each time of ``step_t`` (s), from the side log; NaN for a step
        this system did not run (the wall time of a step run twice, from one context, is the latest)."""
        return np.array([self._wall_times.get(float(t), math.nan) for t in step_t], dtype=float)

    def drop_wall_times(self, before: float) -> None:
        """Forget the wall times of the steps before ``before`` (s): a shift keeps no whole-shift record."""
        self._wall_times = {t: w for t, w in self._wall_times.items() if t >= before}

    def _update(self, context, discrete_state):
        t0 = time.perf_counter()
        t = context.get_time()
        N, core = self._N, self.core
        xd = context.get_discrete_state(self._command).get_value()
        u_last = xd[:2]
        prev_seq = xd[2 : 2 + 2 * N].reshape(N, 2) if xd[-2] > 0.5 else None
        warm = prev_seq if xd[-1] > 0.5 else None
        x_meas = self._state_port.Eval(context)
        window = self._preview.Eval(context).window(t)
        if self._obstacles_port.HasValue(context):
            window.obstacles = self._obstacles_port.Eval(context)
        injected = self.faults.injected(round(t / core.Ts))
        failed = np.full((N, 2), np.nan)
        if not math.isfinite(x_meas.sum()):  # NaN and inf propagate into the sum
            outcome = StepOutcome(failed, False, "non-finite measurement", False)
        elif injected:
            outcome = StepOutcome(failed, False, "injected failure", False)
        else:
            try:
                v_meas = float(self._speed_port.Eval(context)[0]) if self._speed_port.HasValue(context) else None
                estimate = self._estimate_port.Eval(context) if self._estimate_port.HasValue(context) else None
                outcome = core.step(window, x_meas, u_last, v_meas, warm_start=warm, estimate=estimate)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):  # a solver wrapper error is a failed step
                raise_if_interrupted()  # ... unless it is an interrupt that came back from a solver's callback
                outcome = StepOutcome(failed, False, "solver error", False)
        seq = outcome.u_seq
        ok = outcome.success and math.isfinite(seq.sum())  # NaN and inf propagate into the sum
        status = outcome.status if ok or not outcome.success else "non-finite solution"
        if not ok:
            seq = fallback_sequence(
                u_last,
                prev_seq,
                window,
                float(x_meas[3]),
                core.vehicle,
                core.Ts,
                rate_limited=core.settings.formulation == "physical",
            )
        new = discrete_state.get_mutable_vector(self._command)
        new.SetFromVector(np.concatenate([seq[0], seq.reshape(-1), [1.0, 1.0 if ok else 0.0]]))
        discrete_state.get_mutable_vector(self._step).SetFromVector(
            [
                t,
                float(ok),
                _STATUS_CODE.get(status, _STATUS_CODE["solver error"]),
                float(outcome.front),
                float(injected),
                seq[0, 0],
                seq[0, 1],
            ]
        )
        self._wall_times[t] = time.perf_counter() - t0
