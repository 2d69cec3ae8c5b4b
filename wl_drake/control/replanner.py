r"""The plan in force, served from the Context, and replanning from the measured state (issues 13, 24).

:class:`PlanSource` is the loop's trajectory source with the plan in its abstract state
(:class:`~wl_drake.control.replan_policy.SourceState`, the one record of the plan and the site in
force), so that a replan swaps it while the diagram runs. It is a thin system: its update reads the
ports into a :class:`~wl_drake.control.replan_policy.Measurement`, asks the pure
:class:`~wl_drake.control.replan_policy.ReplanPolicy` for a decision, runs the pure
:func:`~wl_drake.control.replan_policy.replan` when the decision asks for one, and stores the next
state those functions return. The policies, the timing and what a failure does:
:mod:`~wl_drake.control.replan_policy`.

The wall time of a replan is data about the machine, not about the run: it is kept outside the
Context, on this system's side log keyed by the decision's time, and filled into the records that
:meth:`PlanSource.replans` returns.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.control.preview import reference_at
from wl_drake.control.replan_policy import (
    Measurement,
    ReplanPolicy,
    ReplanRecord,
    ReplanSettings,
    SourceState,
    after_decision,
    replan,
    swap_due,
)
from wl_drake.planning import Plan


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
        if s.policy != "never" and scenario is None:
            raise ValueError("scenario: replanning needs the site (goal poses, obstacles)")
        self.policy = ReplanPolicy(s)
        self._wall_times: dict[float, float] = {}
        """Side log, outside the Context: decision time (s) -> wall time of its replan (s)."""
        self._state = self.DeclareVectorInputPort("state", 4)
        self._speed = self.DeclareVectorInputPort("speed", 1)
        self._u = self.DeclareVectorInputPort("u_cmd", 2)
        self._stop = self.DeclareVectorInputPort("stop", 8)
        self._index = self.DeclareAbstractState(
            AbstractValue.Make(SourceState(plan, [(plan.t0, plan)], scenario=scenario))
        )
        self._revision = self.DeclareDiscreteState(BasicVector([0.0]))
        deps = {self.abstract_state_ticket(self._index)}
        self.DeclareAbstractOutputPort(
            "plan", lambda: AbstractValue.Make(plan), self._calc_plan, prerequisites_of_calc=deps
        )
        self.DeclareVectorOutputPort("x_ref", 4, self._calc_x, prerequisites_of_calc=deps | {self.time_ticket()})
        self.DeclareVectorOutputPort("u_ref", 2, self._calc_u, prerequisites_of_calc=deps | {self.time_ticket()})
        self.DeclareStateOutputPort("revision", self._revision)
        self.DeclareAbstractOutputPort(
            "obstacles", lambda: AbstractValue.Make([]), self._calc_obstacles, prerequisites_of_calc=deps
        )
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

    # -- replanning: the ports into the pure policy, its result into the state ----------------

    def _measured(self, context) -> Measurement:
        x = np.asarray(self._state.Eval(context), float)
        v = float(self._speed.Eval(context)[0])
        u = np.asarray(self._u.Eval(context), float) if self._u.HasValue(context) else np.zeros(2)
        stopped = bool(self._stop.Eval(context)[0] > 0.5) if self._stop.HasValue(context) else None
        return Measurement(x, v, u, stopped)

    def _start(self, context, state):
        src = self.source_state(context)
        self._commit(
            state, self._decided(src, self.policy.decide_start(src, self._measured(context), context.get_time()))
        )

    def _update(self, context, state):
        t = context.get_time()
        src = swap_due(self.source_state(context), t)
        self._commit(state, self._decided(src, self.policy.decide(src, self._measured(context), t)))

    def _decided(self, src: SourceState, decision) -> SourceState:
        if not decision.replans:
            return after_decision(src, decision)
        replanned = replan(src, decision, self.settings.extra_knots)
        self._wall_times[decision.t] = replanned.wall_time_s
        return after_decision(src, decision, replanned)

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
        src = self.source_state(context)
        # The cycle's timeline starts with its own plan; the policy's memory starts afresh.
        src = replace(
            src,
            plan=plan,
            scenario=scenario,
            pending=None,
            revisions=[(plan.t0, plan)],
            log=list(src.log),
            stop_handled=False,
            last_deviation_t=-math.inf,
            revision=src.revision + 1,
        )
        context.SetAbstractState(int(self._index), src)
        context.SetDiscreteState(int(self._revision), [float(src.revision)])

    def drain(self, context) -> tuple[list[ReplanRecord], list[tuple[float, Plan]]]:
        """The replans (wall times filled in) and revisions so far, removed from this system's ``context``
        and side log (the plan in force stays, as its one revision): a shift keeps no whole-shift record in memory."""
        src = self.source_state(context)
        log, revisions = self.replans(context), list(src.revisions)
        for r in log:
            self._wall_times.pop(r.t, None)
        context.SetAbstractState(int(self._index), replace(src, log=[], revisions=revisions[-1:]))
        return log, revisions

    def replans(self, context) -> list[ReplanRecord]:
        """Every replan of the run so far, with its wall time from the side log (None if not measured
        here: a context not run by this system)."""
        return [replace(r, wall_time_s=self._wall_times.get(r.t)) for r in self.source_state(context).log]

    def revisions(self, context) -> list[tuple[float, Plan]]:
        """(time put in force, plan) of every plan in force so far, the initial one first."""
        return list(self.source_state(context).revisions)
