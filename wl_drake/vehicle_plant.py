"""``ArticulatedVehicle``: the kinematic model of :mod:`wl_drake.model` as a Drake system.

Continuous state ``[x_r, y_r, theta, gamma]``; vector input ``u = [v, gdot]``; outputs
``state`` (rear-axle representation) and ``front_state`` ([x_f, y_f, theta, gamma]).
The derivative is :func:`wl_drake.model.f_rear`, the same function the planner and
the trackers linearise.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.model import VehicleParams, f_rear, rear_to_front


class ArticulatedVehicle(LeafSystem):
    """Kinematic articulated vehicle (paper eq. 1), input ``u``, outputs ``state`` and ``front_state``."""

    def __init__(self, *, params: VehicleParams | None = None, initial_state=(0.0, 0.0, 0.0, 0.0)):
        super().__init__()
        self.params = params or VehicleParams()
        self._state_index = self.DeclareContinuousState(BasicVector(np.asarray(initial_state, float)))
        self._u_port = self.DeclareVectorInputPort("u", 2)
        self.DeclareVectorOutputPort("state", 4, self._calc_state, prerequisites_of_calc={self.xc_ticket()})
        self.DeclareVectorOutputPort("front_state", 4, self._calc_front, prerequisites_of_calc={self.xc_ticket()})

    def set_state(self, context, x) -> None:
        """Set the rear-axle state of this system in its own ``context``."""
        context.SetContinuousState(np.asarray(x, float))

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        u = self._u_port.Eval(context)
        derivatives.get_mutable_vector().SetFromVector(f_rear(x, u, self.params))

    def _calc_state(self, context, output):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    def _calc_front(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()
        output.SetFromVector(rear_to_front(x, self.params))
