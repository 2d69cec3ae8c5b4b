r"""What the multibody plant's sensors report: the kinematic model's state read off the MultibodyPlant's.

From the plant state [q; v] (rear frame orientation quaternion [w, x, y, z], origin p = the
rear-axle centre, velocity pdot, articulation joint angle)::

    x_r, y_r = p_x, p_y
    theta    = atan2(2 (x y + w z), w^2 + x^2 - y^2 - z^2)     (heading of the rear frame's x axis)
    gamma    = q_articulation,   gdot = v_articulation
    v        = pdot . [cos theta, sin theta, 0]               (signed speed of the rear-axle centre)

``state`` and ``speed`` are these plus the high-fidelity plant's seeded measurement noise when
``measurement_noise`` is on (the same table and sample-and-hold, so the same seed gives the same
noise on both plants); ``true_state``, ``true_speed`` are without it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from wl_drake.model import VehicleParams, rear_to_front
from wl_drake.plants.highfidelity.disturbances import noise_table
from wl_drake.plants.highfidelity.params import NoiseParams
from wl_drake.plants.multibody.actuators import rear_axle_speed
from wl_drake.plants.multibody.model import StateIndex


def kinematic_state(x, index: StateIndex) -> list[float]:
    """[x_r, y_r, theta, gamma, v] of the plant state ``x`` (module docstring)."""
    qw, qx, qy, qz = (x[index.quaternion + i] for i in range(4))
    theta = math.atan2(2.0 * (qx * qy + qw * qz), qw * qw + qx * qx - qy * qy - qz * qz)
    return [x[index.position], x[index.position + 1], theta, x[index.articulation], rear_axle_speed(x, index)]


class Measurement(LeafSystem):
    """The plant-interface outputs read off the MultibodyPlant's state.

    Input ``plant_state``; outputs ``state``, ``front_state``, ``speed`` (measured), ``true_state``,
    ``true_speed`` and ``articulation_rate`` (gdot, rad/s). All depend on the input and time only.
    """

    def __init__(
        self, *, vehicle: VehicleParams, index: StateIndex, state_size: int, noise: NoiseParams | None, seed: int
    ):
        super().__init__()
        self._vehicle, self._index = vehicle, index
        self._noise_params = noise
        self._noise = noise_table(noise, seed) if noise is not None else None
        self._x_port = self.DeclareVectorInputPort("plant_state", state_size)
        measured = {self.input_port_ticket(self._x_port.get_index()), self.time_ticket()}
        true = {self.input_port_ticket(self._x_port.get_index())}
        self.DeclareVectorOutputPort(
            "state", 4, lambda c, o: o.SetFromVector(self._measured(c)[:4]), prerequisites_of_calc=measured
        )
        self.DeclareVectorOutputPort("front_state", 4, self._calc_front, prerequisites_of_calc=measured)
        self.DeclareVectorOutputPort(
            "speed", 1, lambda c, o: o.SetFromVector(self._measured(c)[4:]), prerequisites_of_calc=measured
        )
        self.DeclareVectorOutputPort(
            "true_state", 4, lambda c, o: o.SetFromVector(self._true(c)[:4]), prerequisites_of_calc=true
        )
        self.DeclareVectorOutputPort(
            "true_speed", 1, lambda c, o: o.SetFromVector(self._true(c)[4:]), prerequisites_of_calc=true
        )
        self.DeclareVectorOutputPort("articulation_rate", 1, self._calc_rate, prerequisites_of_calc=true)

    def _true(self, context) -> np.ndarray:
        return np.array(kinematic_state(self._x_port.Eval(context), self._index))

    def _measured(self, context) -> np.ndarray:
        true = self._true(context)
        if self._noise is None:
            return true
        # floor(t / period) with a guard so that t = k * period (controller instants) maps to k, as the
        # high-fidelity plant samples the same table.
        k = math.floor(context.get_time() / self._noise_params.period + 1e-9)
        return true + self._noise[k % len(self._noise)]

    def _calc_front(self, context, output) -> None:
        output.SetFromVector(rear_to_front(self._measured(context)[:4], self._vehicle))

    def _calc_rate(self, context, output) -> None:
        output.SetAtIndex(0, self._x_port.Eval(context)[self._index.articulation_rate])
