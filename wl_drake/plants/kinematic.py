r"""The kinematic plant as the closed loop sees it: traction force in, vehicle state out.

It has the ports of every plant of the loop (:mod:`wl_drake.plants.interface`); its
measurements are exact, so ``true_state`` is ``state`` and ``true_speed`` is ``speed``.

Inside, the paper's speed loop needs a speed state that the kinematic model (eq. 1)
lacks, because there ``v`` is an input. :class:`LongitudinalPointMass` supplies it with
the point mass of :mod:`wl_drake.model.longitudinal`::

    m vdot = F - c_rr m g tanh(v / v_s)                                         (*)

and a ``Multiplexer([1, 1])`` forms the kinematic input ``u = [v, gdot]`` of
:class:`ArticulatedVehicle` from the speed and the articulation rate command (the
articulation actuator is taken as ideal, as in eq. 1). The creep that the ``tanh``
regularisation allows below the static resistance (see :mod:`wl_drake.model.longitudinal`)
is accepted: the speed controller's integrator removes it whenever it matters.
"""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Multiplexer

from wl_drake.model import LongitudinalParams, VehicleParams, checks, f_rear, rear_to_front
from wl_drake.plants.interface import PlantBase


@dataclass
class KinematicDisturbance:
    """An optional constant disturbance of the kinematic plant (zero by default), for testing offset-free
    tracking: ``x_r' += -d_lat sin(theta)``, ``y_r' += d_lat cos(theta)``, ``theta' += d_theta``, and the
    kinematics driven by ``v + d_v`` while the speed output reads v."""

    lateral_drift: float = 0.0
    """d_lat: lateral velocity of the rear axle, left positive (m/s)."""
    heading_rate_bias: float = 0.0
    """d_theta: yaw-rate bias (rad/s)."""
    speed_bias: float = 0.0
    """d_v: speed beyond the measured one (m/s), e.g. a tyre radius error."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.in_range(self, "lateral_drift", -1.0, 1.0)
        checks.in_range(self, "heading_rate_bias", -0.5, 0.5)
        checks.in_range(self, "speed_bias", -1.0, 1.0)


class ArticulatedVehicle(LeafSystem):
    """Kinematic articulated vehicle (paper eq. 1), input ``u``, outputs ``state`` and ``front_state``
    (with an optional :class:`KinematicDisturbance`)."""

    def __init__(
        self,
        *,
        params: VehicleParams | None = None,
        initial_state=(0.0, 0.0, 0.0, 0.0),
        disturbance: KinematicDisturbance | None = None,
    ):
        super().__init__()
        self.params = params or VehicleParams()
        self.disturbance = disturbance or KinematicDisturbance()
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
        d = self.disturbance
        if d.lateral_drift or d.heading_rate_bias or d.speed_bias:
            f = f_rear(x, [u[0] + d.speed_bias, u[1]], self.params)
            f += [-d.lateral_drift * np.sin(x[2]), d.lateral_drift * np.cos(x[2]), d.heading_rate_bias, 0.0]
        else:
            f = f_rear(x, u, self.params)
        derivatives.get_mutable_vector().SetFromVector(f)

    def _calc_state(self, context, output):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    def _calc_front(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()
        output.SetFromVector(rear_to_front(x, self.params))


class LongitudinalPointMass(LeafSystem):
    """Point mass of eq. (*): input ``traction_cmd`` (N), output ``speed`` (m/s).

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


# A Diagram subclass, against the house rule, because the plant interface needs a method on every plant.
class KinematicPlant(Diagram, PlantBase):
    """The kinematic plant of the closed loop, a :class:`~wl_drake.plants.interface.Plant` named ``plant``.

    Subsystems ``vehicle`` (:class:`ArticulatedVehicle`), ``longitudinal``
    (:class:`LongitudinalPointMass`) and ``u_mux`` (``Multiplexer([1, 1])`` forming
    ``u = [speed, articulation_rate_cmd]``). Exported ports: those of
    :mod:`wl_drake.plants.interface`, in the order of its tuples.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        params: LongitudinalParams | None = None,
        disturbance: KinematicDisturbance | None = None,
    ):
        super().__init__()
        builder = DiagramBuilder()
        self._vehicle = builder.AddNamedSystem("vehicle", ArticulatedVehicle(params=vehicle, disturbance=disturbance))
        self._longitudinal = builder.AddNamedSystem("longitudinal", LongitudinalPointMass(params=params))
        mux = builder.AddNamedSystem("u_mux", Multiplexer([1, 1]))

        speed = self._longitudinal.GetOutputPort("speed")
        builder.Connect(speed, mux.get_input_port(0))  # Multiplexer ports are unnamed: u[0] = v
        builder.Connect(mux.get_output_port(0), self._vehicle.GetInputPort("u"))

        builder.ExportInput(self._longitudinal.GetInputPort("traction_cmd"), "traction_cmd")
        builder.ExportInput(mux.get_input_port(1), "articulation_rate_cmd")  # u[1] = gdot

        state = self._vehicle.GetOutputPort("state")
        builder.ExportOutput(state, "state")
        builder.ExportOutput(self._vehicle.GetOutputPort("front_state"), "front_state")
        builder.ExportOutput(speed, "speed")
        # No sensor noise in this plant: the measured and the true signals are the same port.
        builder.ExportOutput(state, "true_state")
        builder.ExportOutput(speed, "true_speed")

        builder.BuildInto(self)
        self.set_name("plant")

    def set_initial_state(self, context, x, v: float = 0.0) -> None:
        """Set the pose ``x`` = [x_r, y_r, theta, gamma] and the speed ``v`` (m/s) in ``context``.

        ``context`` is this plant's own context (inside a larger diagram,
        ``plant.GetMyMutableContextFromRoot(root_context)``).
        """
        self._vehicle.set_state(self.GetMutableSubsystemContext(self._vehicle, context), x)
        self._longitudinal.set_speed(self.GetMutableSubsystemContext(self._longitudinal, context), v)


def make_kinematic_plant(
    vehicle: VehicleParams, params: LongitudinalParams | None = None, disturbance: KinematicDisturbance | None = None
) -> KinematicPlant:
    """The kinematic plant named ``plant`` (see :class:`KinematicPlant`)."""
    return KinematicPlant(vehicle, params, disturbance)
