r"""The kinematic plant as the closed loop sees it: traction force in, vehicle state out.

Every plant of the loop (this one and the high-fidelity one) has the same ports, listed
in :data:`PLANT_INPUT_PORTS` and :data:`PLANT_OUTPUT_PORTS`:

* inputs ``traction_cmd`` (longitudinal force, N; negative brakes when moving forward
  or drives in reverse) and ``articulation_rate_cmd`` (rad/s);
* outputs ``state`` = [x_r, y_r, theta, gamma] (what the trackers measure),
  ``front_state`` = [x_f, y_f, theta, gamma], ``speed`` (m/s, what the speed controller
  measures), and ``true_state`` / ``true_speed`` (ground truth for metrics). The
  high-fidelity plant adds noise to ``state`` and ``speed``; here both are exact, so
  ``true_state`` = ``state`` and ``true_speed`` = ``speed``.

Inside, the paper's speed loop needs a speed state that the kinematic model (eq. 1)
lacks, because there ``v`` is an input. :class:`LongitudinalPointMass` supplies it::

    m vdot = F - c_rr m g tanh(v / v_s)                                         (*)

and a ``Multiplexer([1, 1])`` forms the kinematic input ``u = [v, gdot]`` of
:class:`ArticulatedVehicle` from the speed and the articulation
rate command (the articulation actuator is taken as ideal, as in eq. 1).

Rolling resistance is regularised with ``tanh`` instead of ``sign`` so that the
derivative is smooth and the Simulator's error control is not driven to tiny steps at
every change of direction. Consequences: zero force at rest gives exactly zero motion
(tanh(0) = 0), but a force below the static resistance ``c_rr m g`` does not hold the
machine exactly still: it creeps at the speed where ``c_rr m g tanh(v/v_s) = F``,
which is below ``v_s`` (0.05 m/s by default) for ``|F| < 0.76 c_rr m g``. This creep is
accepted; the speed controller's integrator removes it whenever it matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Multiplexer

from wl_drake.model import VehicleParams, f_rear, rear_to_front

PLANT_INPUT_PORTS = ("traction_cmd", "articulation_rate_cmd")
"""Input ports every closed-loop plant exports."""
PLANT_OUTPUT_PORTS = ("state", "front_state", "speed", "true_state", "true_speed")
"""Output ports every closed-loop plant exports."""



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


@dataclass
class LongitudinalParams:
    """Longitudinal point mass of eq. (*) in the module docstring.

    The defaults are a 20 t wheel loader on a gravel surface.
    """

    mass: float = 20000.0
    """Vehicle mass m (kg)."""
    rolling_resistance: float = 0.04
    """Rolling-resistance coefficient c_rr (dimensionless, force / weight)."""
    gravity: float = 9.81
    """Gravitational acceleration g (m/s^2)."""
    smoothing_speed: float = 0.05
    """Speed v_s of the tanh regularisation of sign(v) in the rolling resistance (m/s)."""

    def __post_init__(self) -> None:
        for field in ("mass", "gravity", "smoothing_speed"):
            if not getattr(self, field) > 0.0:
                raise ValueError(f"LongitudinalParams.{field} must be > 0, got {getattr(self, field)}")
        if not self.rolling_resistance >= 0.0:
            raise ValueError(
                f"LongitudinalParams.rolling_resistance must be >= 0, got {self.rolling_resistance}"
            )

    def rolling_resistance_force(self, v):
        """``c_rr m g tanh(v / v_s)`` (N), signed like ``v``; works on floats and arrays."""
        return self.rolling_resistance * self.mass * self.gravity * np.tanh(np.asarray(v) / self.smoothing_speed)


class LongitudinalPointMass(LeafSystem):
    """Point mass with smooth rolling resistance: input ``traction_cmd`` (N), output ``speed`` (m/s).

    One continuous state, the signed speed v of the rear-axle centre (m/s).
    """

    def __init__(self, *, params: LongitudinalParams | None = None, initial_speed: float = 0.0):
        super().__init__()
        self.params = params or LongitudinalParams()
        self.DeclareContinuousState(BasicVector([float(initial_speed)]), 0, 0, 1)
        self._traction_port = self.DeclareVectorInputPort("traction_cmd", 1)
        # The speed depends on the state only, so a controller may feed back through
        # this system without an algebraic loop.
        self._speed_port = self.DeclareVectorOutputPort(
            "speed", 1, self._calc_speed, prerequisites_of_calc={self.xc_ticket()}
        )

    def set_speed(self, context, v: float) -> None:
        """Set the speed state (m/s) in this system's own ``context``."""
        context.SetContinuousState([float(v)])

    def DoCalcTimeDerivatives(self, context, derivatives):
        v = context.get_continuous_state_vector().GetAtIndex(0)
        force = self._traction_port.Eval(context)[0]
        p = self.params
        vdot = (force - float(p.rolling_resistance_force(v))) / p.mass
        derivatives.get_mutable_vector().SetAtIndex(0, vdot)

    def _calc_speed(self, context, output):
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))


def make_kinematic_plant(vehicle: VehicleParams, params: LongitudinalParams | None = None) -> Diagram:
    """The kinematic plant of the closed loop as a Diagram named ``plant``.

    Subsystems ``vehicle`` (:class:`ArticulatedVehicle`), ``longitudinal``
    (:class:`LongitudinalPointMass`) and ``u_mux`` (``Multiplexer([1, 1])`` forming
    ``u = [speed, articulation_rate_cmd]``). Exported ports: :data:`PLANT_INPUT_PORTS`
    and :data:`PLANT_OUTPUT_PORTS`.
    """
    builder = DiagramBuilder()
    vehicle_system = builder.AddNamedSystem("vehicle", ArticulatedVehicle(params=vehicle))
    longitudinal = builder.AddNamedSystem("longitudinal", LongitudinalPointMass(params=params))
    mux = builder.AddNamedSystem("u_mux", Multiplexer([1, 1]))

    speed = longitudinal.GetOutputPort("speed")
    builder.Connect(speed, mux.get_input_port(0))  # Multiplexer ports are unnamed: u[0] = v
    builder.Connect(mux.get_output_port(0), vehicle_system.GetInputPort("u"))

    builder.ExportInput(longitudinal.GetInputPort("traction_cmd"), "traction_cmd")
    builder.ExportInput(mux.get_input_port(1), "articulation_rate_cmd")  # u[1] = gdot

    state = vehicle_system.GetOutputPort("state")
    builder.ExportOutput(state, "state")
    builder.ExportOutput(vehicle_system.GetOutputPort("front_state"), "front_state")
    builder.ExportOutput(speed, "speed")
    # No sensor noise in this plant: the measured and the true signals are the same port.
    builder.ExportOutput(state, "true_state")
    builder.ExportOutput(speed, "true_speed")

    diagram = builder.Build()
    diagram.set_name("plant")
    return diagram


def set_plant_initial_state(plant_diagram: Diagram, plant_context, x, v: float = 0.0) -> None:
    """Set the vehicle state ``x`` = [x_r, y_r, theta, gamma] and the speed ``v`` (m/s).

    ``plant_context`` is the plant diagram's own context (for a plant inside a larger
    diagram, ``root.GetMutableSubsystemContext(plant_diagram, root_context)``).
    """
    vehicle_system = plant_diagram.GetSubsystemByName("vehicle")
    vehicle_system.set_state(plant_diagram.GetMutableSubsystemContext(vehicle_system, plant_context), x)
    longitudinal = plant_diagram.GetSubsystemByName("longitudinal")
    longitudinal.set_speed(plant_diagram.GetMutableSubsystemContext(longitudinal, plant_context), v)
