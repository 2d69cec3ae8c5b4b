"""The contract every plant of the closed loop keeps, so that one argument swaps them.

A plant is a Drake System named ``plant`` with the input ports :data:`PLANT_INPUT_PORTS`
and (at least) the output ports :data:`PLANT_OUTPUT_PORTS`, and a method
:meth:`Plant.set_initial_state`:

* inputs ``traction_cmd`` (longitudinal force at the wheels, N; a command opposing the
  motion brakes, at rest or while reversing a negative one drives in reverse) and
  ``articulation_rate_cmd`` (rad/s);
* outputs ``state`` = [x_r, y_r, theta, gamma] (measured: what the trackers see),
  ``front_state`` = [x_f, y_f, theta, gamma] (the front axle of the measured ``state``),
  ``speed`` (measured signed speed of the rear-axle centre along theta, m/s: what the speed
  controller sees), and ``true_state`` / ``true_speed`` (ground truth, for the metrics).

No output depends directly on the inputs (the high-fidelity plant with its lags switched off
excepted, and only for its extra outputs), so any controller may close the loop on them.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

PLANT_INPUT_PORTS = ("traction_cmd", "articulation_rate_cmd")
"""Input ports every closed-loop plant exports."""
PLANT_OUTPUT_PORTS = ("state", "front_state", "speed", "true_state", "true_speed")
"""Output ports every closed-loop plant exports (a plant may add more)."""


@runtime_checkable
class Plant(Protocol):
    """A closed-loop plant: a System with the ports above and :meth:`set_initial_state`.

    ``isinstance(system, Plant)`` checks the methods only; the port names are checked by
    ``tests/test_plant_interface.py`` for every plant.
    """

    def get_name(self) -> str:
        """``"plant"``."""

    def GetInputPort(self, port_name: str):
        """The input port named ``port_name`` (one of :data:`PLANT_INPUT_PORTS`)."""

    def GetOutputPort(self, port_name: str):
        """The output port named ``port_name`` (one of :data:`PLANT_OUTPUT_PORTS` or an extra one)."""

    def set_initial_state(self, context, x, v: float = 0.0) -> None:
        """Start at pose ``x`` = [x_r, y_r, theta, gamma] with speed ``v`` (m/s), actuators at rest.

        ``context`` is the plant's own context (inside a larger diagram,
        ``plant.GetMyMutableContextFromRoot(root_context)``); afterwards ``true_state`` is ``x``
        and ``true_speed`` is ``v``.
        """
