r"""An example plant plugin: wl-drake's kinematic plant with a first-order lag on the articulation rate.

The articulation servo of a real machine does not follow its rate command at once::

    tau gdot' = gdot_cmd - gdot

and the kinematics (eq. 1) are driven by the lagged rate ``gdot`` and by the speed of the point mass
(the kinematic plant's speed loop). Built from wl-drake's public pieces (``wl_drake.plants``:
:class:`ArticulatedVehicle`, :class:`LongitudinalPointMass`, :class:`PlantBase`, :class:`PlantSpec`)
and Drake's ``FirstOrderLowPassFilter``, and registered by an entry point in this package's
``pyproject.toml``; wl-drake is not changed to run it.
"""

# No ``from __future__ import annotations``: wl-drake's configuration loader reads the field types at run time.
from dataclasses import dataclass

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import FirstOrderLowPassFilter, Multiplexer

from wl_drake.plants import ArticulatedVehicle, LongitudinalPointMass, PlantBase, PlantRequest, PlantSpec

__all__ = ["LaggedParams", "LaggedSteeringPlant", "SPEC"]


@dataclass
class LaggedParams:
    """The plant's own parameters, read from ``plants: {lagged: {...}}`` of a ``--settings`` file."""

    time_constant_s: float = 0.3
    """tau of the articulation servo (s)."""

    def validate(self) -> None:
        if not 0.0 < self.time_constant_s <= 10.0:
            raise ValueError(f"time_constant_s: must be in (0, 10], got {self.time_constant_s!r}")


class LaggedSteeringPlant(Diagram, PlantBase):
    """The kinematic plant with the articulation lag; wl-drake's plant ports and methods. No payload:
    :class:`PlantBase` gives ``set_payload_until`` (nothing to do) and ``advance_to`` (``AdvanceTo``)."""

    def __init__(self, vehicle, longitudinal=None, params: LaggedParams | None = None):
        super().__init__()
        params = params or LaggedParams()
        builder = DiagramBuilder()
        self._vehicle = builder.AddNamedSystem("vehicle", ArticulatedVehicle(params=vehicle))
        self._longitudinal = builder.AddNamedSystem("longitudinal", LongitudinalPointMass(params=longitudinal))
        self._servo = builder.AddNamedSystem("servo", FirstOrderLowPassFilter(params.time_constant_s, 1))
        mux = builder.AddNamedSystem("u_mux", Multiplexer([1, 1]))
        speed = self._longitudinal.GetOutputPort("speed")
        builder.Connect(speed, mux.get_input_port(0))
        builder.Connect(self._servo.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(0), self._vehicle.GetInputPort("u"))
        builder.ExportInput(self._longitudinal.GetInputPort("traction_cmd"), "traction_cmd")
        builder.ExportInput(self._servo.get_input_port(), "articulation_rate_cmd")
        state = self._vehicle.GetOutputPort("state")
        for name, port in (
            ("state", state),
            ("front_state", self._vehicle.GetOutputPort("front_state")),
            ("speed", speed),
            ("true_state", state),
            ("true_speed", speed),
        ):
            builder.ExportOutput(port, name)
        builder.BuildInto(self)
        self.set_name("plant")

    def set_initial_state(self, context, x, v: float = 0.0) -> None:
        """Pose ``x``, speed ``v``, the servo at rest (this plant's own ``context``)."""
        self._vehicle.set_state(self.GetMutableSubsystemContext(self._vehicle, context), x)
        self._longitudinal.set_speed(self.GetMutableSubsystemContext(self._longitudinal, context), v)
        self._servo.set_initial_output_value(self.GetMutableSubsystemContext(self._servo, context), [0.0])


def make_plant(request: PlantRequest) -> LaggedSteeringPlant:
    """The factory wl-drake calls: the vehicle, the kinematic plant's point mass, this plant's parameters."""
    return LaggedSteeringPlant(request.vehicle, request.settings.longitudinal, request.params)


SPEC = PlantSpec(factory=make_plant, label="kinematic, steering lag", has_payload=False, Params=LaggedParams)
"""What the entry point names: no identified model (the trackers predict with the 'lag' model), no
estimator by default, drawn in Meshcat from its state like the kinematic plant."""
