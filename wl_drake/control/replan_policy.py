r"""When to replan and the replan itself, as pure functions of the plan in force (issue 24).

No Context here: :class:`ReplanPolicy` is given the state of the plan in force (:class:`SourceState`),
the measurement (:class:`Measurement`) and the time, and returns a :class:`Decision` without changing
anything; :func:`replan` runs the replan a decision asks for and returns the new plan or the failure;
:func:`after_replan` and :func:`swap_due` return the next :class:`SourceState`. The thin system that
serves the plan (:class:`~wl_drake.control.replanner.PlanSource`) feeds them from its ports and
holds what they return in its abstract state. Policies (``ReplanSettings.policy``):

* ``never``: the plan it was built with (the paper's experiment: one offline plan);
* ``start``: plan the first half from the measured initial pose before moving;
* ``deviation``: replan the rest of the current half when the tracking error (the rear axle's
  distance to the plan in force) exceeds ``deviation_m``, and after a safe stop;
* ``cusp``: replan at each planned cusp and at the start of each half.

Timing (repeatable: the latency is a setting, not the wall time): a decision at ``t_d`` (half a
period after a tracker step) takes the measured state, carries it forward with the command in
force over ``latency_s`` to the swap knot ``t_s`` (the first knot at or after ``t_d + latency_s``),
and replans the rest of the half from there with that command as the new plan's first input
(:func:`~wl_drake.planning.replan_rest`), so the reference is continuous at the swap. The new
plan is put in force at the update just before the tracker's step at ``t_s``. A replan that fails
keeps the plan in force and is counted. When the rest of the half is too short to reach its goal, a
replan adds ``extra_knots`` in turn (the half is lengthened, the cycle's timeline follows the plan in
force); with none (the default of run, compare and sweep) it fails and is counted.
"""

# No ``from __future__ import annotations``: the configuration loader reads ReplanSettings' field types.
import math
from dataclasses import dataclass, field, replace

import numpy as np

from wl_drake.control.preview import locate
from wl_drake.model import VehicleParams, checks, euler_rollout
from wl_drake.planning import Plan, cusp_indices, replan_rest, splice

REPLAN_POLICIES = ("never", "start", "deviation", "cusp")
REPLAN_FIELDS = ("t", "t_swap", "reason", "success", "wall_time_s", "iterations", "knot", "half")
"""The entries of a replan record (``reason`` an index into :data:`REPLAN_REASONS`)."""
REPLAN_REASONS = ("start", "deviation", "safe stop", "cusp", "half start")
DEVIATION_WINDOW_KNOTS = 10
"""Knots either side of the current one searched for the plan's nearest point (-): 2 s at Ts = 0.2 s,
so that the error is to this part of the plan, not to where the other leg passes nearby."""


@dataclass
class ReplanSettings:
    """When and how the loop replans from the measured state (module docstring)."""

    policy: str = "never"
    """'never' (default for run, compare, sweep), 'start', 'deviation' or 'cusp'."""
    latency_s: float = 0.4
    """Time from the decision to the swap (s): two tracker periods, a setting so that runs repeat."""
    deviation_m: float = 0.3
    """Tracking error that triggers a 'deviation' replan (m)."""
    min_interval_s: float = 2.0
    """Least time between two 'deviation' replans (s): a replan needs time to take effect."""
    min_knots_left: int = 5
    """No replan closer than this many knots to the end of a half (the machine is stopping there)."""
    extra_knots: list[int] = field(default_factory=list)
    """Knots a replan may add, in turn, when the rest of the half does not plan in its own (-): empty
    (run, compare, sweep: the cycle keeps the offline plan's timeline, as measured in docs/safety.md);
    a working shift lengthens ([25, 50]: 5 s, 10 s at Ts = 0.2 s)."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.one_of(self, "policy", REPLAN_POLICIES)
        checks.in_range(self, "latency_s", 0.0, 10.0)
        checks.positive(self, "deviation_m", "min_interval_s")
        checks.integer_in(self, "min_knots_left", 1, 1000)
        if not all(isinstance(e, int) and not isinstance(e, bool) and 0 < e <= 1000 for e in self.extra_knots):
            raise ValueError(f"extra_knots: must be ints in [1, 1000], got {list(self.extra_knots)}")


@dataclass
class ReplanRecord:
    """One replan: when it was decided and swapped, why, and how it went."""

    t: float
    t_swap: float
    reason: str
    success: bool
    wall_time_s: float | None
    """Wall time of the replan (s): data about the machine, so None in the Context; the plan source
    keeps it on a side log and fills it in (:meth:`~wl_drake.control.replanner.PlanSource.replans`)."""
    iterations: int | None
    knot: int
    half: int
    status: str = ""


@dataclass
class Pending:
    """A replanned plan waiting for its swap time ``t_swap`` (s)."""

    plan: Plan
    t_swap: float


@dataclass
class SourceState:
    """The plan in force, its revisions (start time, plan), a pending swap, the log, the policy's memory
    and the site in force (its obstacles: a working shift moves the truck every cycle)."""

    plan: Plan
    revisions: list = field(default_factory=list)
    pending: Pending | None = None
    log: list = field(default_factory=list)
    last_deviation_t: float = -math.inf
    stop_handled: bool = False
    scenario: object = None
    revision: int = 0
    """Plans put in force after the first: replans that succeeded and cycles begun (the ``revision`` output)."""


@dataclass(frozen=True)
class Measurement:
    """What the policy sees at a decision."""

    x: np.ndarray
    """Measured rear-axle state [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    v: float
    """Measured speed (m/s)."""
    u: np.ndarray
    """The command in force [v_ref (m/s), gdot (rad/s)]."""
    stopped: bool | None = None
    """The supervisor's stop is latched; None: no supervisor connected."""

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.x)) and math.isfinite(self.v))


@dataclass(frozen=True)
class Decision:
    """What the policy decided at time ``t``: the policy's memory after it, and the replan to run, if any."""

    t: float
    stop_handled: bool
    last_deviation_t: float
    trigger: str = ""
    """What fired ('' none); it replans only when ``half`` is set (not too close to the half's end)."""
    t_swap: float = math.nan
    half: int | None = None
    knot: int = 0
    x_swap: np.ndarray | None = None
    """The state at the swap: the measurement carried forward over the latency."""
    u_swap: np.ndarray | None = None
    """The new plan's first input: the command in force (zero after a safe stop)."""
    immediate: bool = False
    """Put in force at once ('start'), not at ``t_swap``."""

    @property
    def replans(self) -> bool:
        return self.half is not None


@dataclass(frozen=True)
class Replanned:
    """The outcome of :func:`replan`: the new plan (None on failure) and the record of the replan."""

    plan: Plan | None
    record: ReplanRecord
    wall_time_s: float
    """Wall time of the replan (s), reported beside the record, never read by a rule."""


def carried_forward(x, v: float, u, dt: float, p: VehicleParams, steps: int = 8) -> np.ndarray:
    """The pose after ``dt`` (s) from ``x`` under the held command ``u`` = [v_ref, gdot], the speed
    taken as ``v`` moving to v_ref at a_max (Euler in ``steps`` steps): the state at the swap."""
    x = np.asarray(x, float)
    if dt <= 0.0:
        return x.copy()
    h = dt / steps
    d = float(u[0]) - v
    speeds = v + math.copysign(1.0, d) * np.minimum(abs(d), np.arange(steps) * p.a_max * h)
    return euler_rollout(x, speeds, np.full(steps, float(u[1])), h, p)[-1]


class ReplanPolicy:
    """Decides when to replan (``settings.policy``), from the state of the plan in force alone."""

    def __init__(self, settings: ReplanSettings):
        self.settings = settings

    def decide_start(self, src: SourceState, m: Measurement, t: float) -> Decision:
        """'start': plan the first half from the measured pose, put in force at once (a non-finite
        measurement: no replan)."""
        keep = Decision(t, src.stop_handled, src.last_deviation_t)
        if not np.all(np.isfinite(m.x)):
            return keep
        return replace(
            keep,
            trigger="start",
            t_swap=0.0,
            half=0,
            knot=0,
            x_swap=np.asarray(m.x, float).copy(),
            u_swap=np.zeros(2),
            immediate=True,
        )

    def decide(self, src: SourceState, m: Measurement, t: float) -> Decision:
        """The decision of the periodic update at ``t`` (s); none while a swap is pending."""
        keep = Decision(t, src.stop_handled, src.last_deviation_t)
        if src.pending is not None or not m.finite:
            return keep
        decision = self._trigger(src, m, t)
        if not decision.trigger:
            return decision
        s, plan = self.settings, src.plan
        t_swap = plan.t0 + plan.Ts * math.ceil((t - plan.t0 + s.latency_s) / plan.Ts - 1e-9)
        half, k = locate(plan, t_swap)
        if half != locate(plan, t)[0] or k > plan.halves[half].N - s.min_knots_left:
            return decision  # the trigger is remembered (interval, stop handled), no replan
        x_swap = carried_forward(m.x, m.v, m.u, t_swap - t, src.scenario.vehicle)
        u_swap = np.zeros(2) if decision.trigger == "safe stop" else np.asarray(m.u, float).copy()
        return replace(decision, t_swap=t_swap, half=half, knot=k, x_swap=x_swap, u_swap=u_swap)

    def _trigger(self, src: SourceState, m: Measurement, t: float) -> Decision:
        s, plan = self.settings, src.plan
        keep = Decision(t, src.stop_handled, src.last_deviation_t)
        half, k = locate(plan, t)
        if s.policy == "cusp":
            k_next = k + 1  # the knot of the next tracker step
            if k_next in {int(c) for c in cusp_indices(plan.halves[half].u[:, 0])}:
                return replace(keep, trigger="cusp")
            return replace(keep, trigger="half start") if k_next == 1 else keep
        if s.policy != "deviation":
            return keep
        if m.stopped is not None:
            if m.stopped and not src.stop_handled:
                return replace(keep, trigger="safe stop", stop_handled=True)
            if not m.stopped:
                keep = replace(keep, stop_handled=False)
        if t - src.last_deviation_t < s.min_interval_s:
            return keep
        h = plan.halves[half]
        if k > h.N:
            # Past the plan's end: the machine waits for the next cycle's plan (or for the planner to give
            # it up), and the next half is not this plan's to replan (the window beside the knot is empty:
            # the decision raised when a shift's next plan came late, 2026-12-24).
            return keep
        lo, hi = max(0, k - DEVIATION_WINDOW_KNOTS), min(h.N, k + DEVIATION_WINDOW_KNOTS)
        error = float(np.min(np.hypot(h.x[lo : hi + 1, 0] - m.x[0], h.x[lo : hi + 1, 1] - m.x[1])))
        if error > s.deviation_m:
            return replace(keep, trigger="deviation", last_deviation_t=t)
        return keep


def replan(src: SourceState, decision: Decision, extra_knots=()) -> Replanned:
    """Run the replan ``decision`` asks for on the plan and site in force: the new whole plan, or None."""
    if not decision.replans:
        raise ValueError("decision: it asks for no replan")
    half, k = decision.half, decision.knot
    result = replan_rest(
        src.plan, half, k, decision.x_swap, decision.u_swap, src.scenario, extra_knots=tuple(extra_knots)
    )
    record = ReplanRecord(
        decision.t,
        decision.t_swap,
        decision.trigger,
        result.success,
        None,
        result.iterations,
        k,
        half,
        result.status if result.success else result.reason,
    )
    new = None
    if result.success:
        # The half's solve time is the machine's, reported as ``wall_time_s``: the plan put in the Context
        # carries none (0, as a plan that was not timed), so that the Context holds the run alone.
        new = splice(src.plan, half, k, replace(result.half, solve_time_s=0.0))
    return Replanned(new, record, result.wall_time_s)


def after_decision(src: SourceState, decision: Decision, replanned: Replanned | None = None) -> SourceState:
    """The source state after ``decision`` (its memory) and, when it replanned, ``replanned`` (logged;
    on success put in force at once or left pending until its swap). ``src`` is not changed."""
    new = replace(
        src,
        revisions=list(src.revisions),
        log=list(src.log),
        stop_handled=decision.stop_handled,
        last_deviation_t=decision.last_deviation_t,
    )
    if replanned is None:
        return new
    new.log.append(replanned.record)
    if replanned.plan is None:
        return new
    new.revision += 1
    if decision.immediate:
        new.plan = replanned.plan
        new.revisions.append((decision.t_swap, replanned.plan))
    else:
        new.pending = Pending(replanned.plan, decision.t_swap)
    return new


def swap_due(src: SourceState, t: float) -> SourceState:
    """The source state at the update at ``t`` (s): a pending plan put in force at the update before
    the tracker's step at its swap time (``src`` itself when none is due)."""
    if src.pending is None or t < src.pending.t_swap - src.plan.Ts:
        return src
    return replace(
        src, plan=src.pending.plan, revisions=[*src.revisions, (src.pending.t_swap, src.pending.plan)], pending=None
    )
