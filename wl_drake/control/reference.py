r"""Serving the plan inside a diagram: the held reference and the plan itself.

Time base as in :mod:`wl_drake.control.preview`.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from wl_drake.control.preview import reference_at
from wl_drake.planning import Plan


class PlannedTrajectory(LeafSystem):
    """Serves a :class:`~wl_drake.plan.Plan`: outputs ``x_ref``, ``u_ref`` and ``plan`` (abstract)."""

    def __init__(self, plan: Plan):
        super().__init__()
        self.plan = plan
        # The references depend on the clock alone; the plan on nothing that changes.
        self.DeclareVectorOutputPort("x_ref", 4, self._calc_x, prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("u_ref", 2, self._calc_u, prerequisites_of_calc={self.time_ticket()})
        self.DeclareAbstractOutputPort("plan", lambda: AbstractValue.Make(plan), self._calc_plan,
                                       prerequisites_of_calc={self.nothing_ticket()})

    def _calc_x(self, context, output):
        output.SetFromVector(reference_at(self.plan, context.get_time())[0])

    def _calc_u(self, context, output):
        output.SetFromVector(reference_at(self.plan, context.get_time())[1])

    def _calc_plan(self, context, output):
        output.set_value(self.plan)
