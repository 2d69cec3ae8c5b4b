r"""The plan in force, served from the Context, and replanning from the measured state (issue 13).

:class:`PlanSource` is the loop's trajectory source with the plan in its abstract state, so that a
replan swaps it while the diagram runs. Its policy (``ReplanSettings.policy``):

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
keeps the plan in force and is counted; the wall time of every replan is logged beside it.
When the rest of the half is too short to reach its goal, a replan adds ``extra_knots`` in turn (the
half is lengthened, the cycle's timeline follows the plan in force); with none (the default of run,
compare and sweep) it fails and is counted.
"""

# No ``from __future__ import annotations``: the configuration loader reads ReplanSettings' field types.
import math
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.control.preview import locate, reference_at
from wl_drake.model import VehicleParams, checks, euler_rollout
from wl_drake.planning import Plan, cusp_indices, replan_rest, splice

REPLAN_POLICIES = ("never", "start", "deviation", "cusp")
REPLAN_FIELDS = ("t", "t_swap", "reason", "success", "wall_time_s", "iterations", "knot", "half")
"""The entries of a replan record (``reason`` an index into :data:`REPLAN_REASONS`)."""
REPLAN_REASONS = ("start", "deviation", "safe stop", "cusp", "half start")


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
    wall_time_s: float
    iterations: int | None
    knot: int
    half: int
    status: str = ""


@dataclass
class _Pending:
    plan: Plan
    t_swap: float


@dataclass
class SourceState:
    """The abstract state: the plan in force, its revisions (start time, plan), a pending swap, the log,
    and the site in force (its obstacles: a working shift moves the truck every cycle)."""

    plan: Plan
    revisions: list = field(default_factory=list)
    pending: _Pending | None = None
    log: list = field(default_factory=list)
    last_deviation_t: float = -math.inf
    stop_handled: bool = False
    scenario: object = None
    revision: int = 0
    """Plans put in force after the first: replans that succeeded and cycles begun (the ``revision`` output)."""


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


class PlanSource(LeafSystem):
    """Serves the plan in force (outputs ``plan``, ``x_ref``, ``u_ref``, ``revision``, ``obstacles``) and replans.

    Inputs (used by the replanning policies): ``state`` and ``speed`` (measured), ``u_cmd`` (the
    command in force) and, optionally, ``stop`` (the supervisor's stop record). ``revision`` counts
    the plans put in force after the first, replans and cycles (the supervisor releases its latch on
    a new revision); ``obstacles`` gives the rectangles of the site in force (:meth:`begin_cycle`).
    """

    def __init__(self, plan: Plan, scenario=None, settings: ReplanSettings | None = None):
        super().__init__()
        self.settings = s = settings or ReplanSettings()
        self.scenario = scenario
        if s.policy != "never" and scenario is None:
            raise ValueError("scenario: replanning needs the site (goal poses, obstacles)")
        self._initial = plan
        self._state = self.DeclareVectorInputPort("state", 4)
        self._speed = self.DeclareVectorInputPort("speed", 1)
        self._u = self.DeclareVectorInputPort("u_cmd", 2)
        self._stop = self.DeclareVectorInputPort("stop", 8)
        self._index = self.DeclareAbstractState(AbstractValue.Make(SourceState(plan, [(plan.t0, plan)],
                                                                               scenario=scenario)))
        self._revision = self.DeclareDiscreteState(BasicVector([0.0]))
        deps = {self.abstract_state_ticket(self._index)}
        self.DeclareAbstractOutputPort("plan", lambda: AbstractValue.Make(plan), self._calc_plan,
                                       prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("x_ref", 4, self._calc_x, prerequisites_of_calc=deps | {self.time_ticket()})
        self.DeclareVectorOutputPort("u_ref", 2, self._calc_u, prerequisites_of_calc=deps | {self.time_ticket()})
        self.DeclareStateOutputPort("revision", self._revision)
        self.DeclareAbstractOutputPort("obstacles", lambda: AbstractValue.Make([]), self._calc_obstacles,
                                       prerequisites_of_calc=deps)
        if s.policy != "never":
            if s.policy == "start":
                self.DeclareInitializationUnrestrictedUpdateEvent(self._start)
            self.DeclarePeriodicUnrestrictedUpdateEvent(plan.Ts, plan.Ts / 2.0, self._update)

    # -- outputs ------------------------------------------------------------------------------

    def source_state(self, context) -> SourceState:
        return context.get_abstract_state(int(self._index)).get_value()

    def plan_in_force(self, context) -> Plan:
        return self.source_state(context).plan

    def _calc_plan(self, context, output):
        output.set_value(self.plan_in_force(context))

    def _calc_obstacles(self, context, output):
        scenario = self.source_state(context).scenario
        output.set_value(scenario.rectangles() if scenario is not None else [])

    def _calc_x(self, context, output):
        output.SetFromVector(reference_at(self.plan_in_force(context), context.get_time())[0])

    def _calc_u(self, context, output):
        output.SetFromVector(reference_at(self.plan_in_force(context), context.get_time())[1])

    # -- replanning ---------------------------------------------------------------------------

    def _copy(self, context) -> SourceState:
        """The source state to update (its lists copied: the Context's value is replaced, not mutated)."""
        src = self.source_state(context)
        return replace(src, revisions=list(src.revisions), log=list(src.log))

    def _measured(self, context):
        x = np.asarray(self._state.Eval(context), float)
        v = float(self._speed.Eval(context)[0])
        u = np.asarray(self._u.Eval(context), float) if self._u.HasValue(context) else np.zeros(2)
        return x, v, u

    def _start(self, context, state):
        x, _, _ = self._measured(context)
        src = self._copy(context)
        if np.all(np.isfinite(x)):
            self._replan(src, context.get_time(), 0, 0, x, np.zeros(2), "start", t_swap=0.0, immediate=True)
        self._commit(state, src)

    def _update(self, context, state):
        t = context.get_time()
        src = self._copy(context)
        s, plan = self.settings, src.plan
        if src.pending is not None and t >= src.pending.t_swap - plan.Ts:
            src.plan = src.pending.plan
            src.revisions.append((src.pending.t_swap, src.plan))
            src.pending = None
        x, v, u = self._measured(context)
        if src.pending is None and np.all(np.isfinite(x)) and math.isfinite(v):
            reason = self._trigger(context, src, t, x)
            if reason:
                t_swap = plan.t0 + plan.Ts * math.ceil((t - plan.t0 + s.latency_s) / plan.Ts - 1e-9)
                half, k = locate(plan, t_swap)
                if half == locate(plan, t)[0] and k <= plan.halves[half].N - s.min_knots_left:
                    x_swap = carried_forward(x, v, u, t_swap - t, self.scenario.vehicle)
                    u_swap = np.zeros(2) if reason == "safe stop" else u
                    self._replan(src, t, half, k, x_swap, u_swap, reason, t_swap=t_swap)
        self._commit(state, src)

    def _trigger(self, context, src: SourceState, t: float, x) -> str:
        s, plan = self.settings, src.plan
        half, k = locate(plan, t)
        if s.policy == "cusp":
            k_next = k + 1  # the knot of the next tracker step
            starts = k_next == 1
            cusps = set(int(c) for c in cusp_indices(plan.halves[half].u[:, 0]))
            if k_next in cusps:
                return "cusp"
            return "half start" if starts else ""
        if s.policy != "deviation":
            return ""
        if self._stop.HasValue(context):
            stopped = self._stop.Eval(context)[0] > 0.5
            if stopped and not src.stop_handled:
                src.stop_handled = True
                return "safe stop"
            if not stopped:
                src.stop_handled = False
        if t - src.last_deviation_t < s.min_interval_s:
            return ""
        h = plan.halves[half]
        lo, hi = max(0, k - 10), min(h.N, k + 10)
        error = float(np.min(np.hypot(h.x[lo:hi + 1, 0] - x[0], h.x[lo:hi + 1, 1] - x[1])))
        if error > s.deviation_m:
            src.last_deviation_t = t
            return "deviation"
        return ""

    def _replan(self, src: SourceState, t: float, half: int, k: int, x, u, reason: str, *, t_swap: float,
                immediate: bool = False) -> None:
        result = replan_rest(src.plan, half, k, x, u, src.scenario, extra_knots=tuple(self.settings.extra_knots))
        src.log.append(ReplanRecord(t, t_swap, reason, result.success, result.wall_time_s, result.iterations, k, half,
                                    result.status if result.success else result.reason))
        if not result.success:
            return
        new = splice(src.plan, half, k, result.half)
        src.revision += 1
        if immediate:
            src.plan = new
            src.revisions.append((t_swap, new))
        else:
            src.pending = _Pending(new, t_swap)

    def _commit(self, state, src: SourceState) -> None:
        state.get_mutable_abstract_state(int(self._index)).set_value(src)
        state.get_mutable_discrete_state(int(self._revision)).SetFromVector([float(src.revision)])

    # -- a working shift: one cycle after another in one Simulator -------------------------------

    def begin_cycle(self, context, plan: Plan, scenario) -> None:
        """Put ``plan`` (starting now: ``plan.t0`` = the context's time) and the site it was planned on
        (the truck where it stands this cycle) in force, in this system's ``context``, between two
        ``AdvanceTo`` calls. A new revision: a latched stop is released at the supervisor's next check."""
        t = context.get_time()
        if abs(plan.t0 - t) > 1e-9 * max(1.0, t):
            raise ValueError(f"begin_cycle: the plan starts at t0 = {plan.t0:g} s, the context is at {t:g} s")
        src = self._copy(context)
        src.plan, src.scenario, src.pending = plan, scenario, None
        src.revisions = [(plan.t0, plan)]  # the cycle's timeline starts with its own plan
        src.stop_handled, src.last_deviation_t = False, -math.inf
        src.revision += 1
        context.SetAbstractState(int(self._index), src)
        context.SetDiscreteState(int(self._revision), [float(src.revision)])

    def drain(self, context) -> tuple[list[ReplanRecord], list[tuple[float, Plan]]]:
        """The replans and revisions so far, removed from this system's ``context`` (the plan in force
        stays, as its one revision): a shift keeps no whole-shift record in memory."""
        src = self._copy(context)
        log, revisions = src.log, src.revisions
        src.log, src.revisions = [], [revisions[-1]] if revisions else []
        context.SetAbstractState(int(self._index), src)
        return log, revisions

    def replans(self, context) -> list[ReplanRecord]:
        """Every replan of the run so far."""
        return list(self.source_state(context).log)

    def revisions(self, context) -> list[tuple[float, Plan]]:
        """(time put in force, plan) of every plan in force so far, the initial one first."""
        return list(self.source_state(context).revisions)
