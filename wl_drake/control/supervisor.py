r"""The safety supervisor: between the tracker and the plant, it stops the machine rather than let
an axle point come within the stop margin of the pile or the truck.

At each tracker period, just after the tracker has issued its command, the supervisor predicts
the axle points (rear axle, joint, front axle: the points the planner keeps clear) from the
measured state under a stopping manoeuvre: the command held for ``reaction_s``, then braking to
rest with the articulation rate at zero::

    v(0) = v_meas,   dv/dt = a_cmd (t < reaction_s),   then  dv/dt = -sign(v) min(|v| / tau, a_brake)
    x(t) of eq. (1) under [v(t), gdot(t)],  gdot = gdot_cmd (t < reaction_s), then 0

where ``a_cmd`` moves v towards the commanded v_ref at the vehicle's a_max. If the predicted
clearance ``min_t min_j sd_m(p_j(x(t)))`` falls below ``stop_margin`` (or the measurement is not
finite), the supervisor overrides: speed command 0 and articulation rate 0, latched to the end
of the run (no replanning yet). Otherwise it passes the tracker's command through.

The supervisor holds the command it approved in its discrete state (no direct feedthrough); its
decision runs ``check_delay_s`` after each tracker update so that it judges the command just
issued. The stop (time, pose, predicted clearance, reason) is kept in its state: a stop is
never silent. It does not depend on the tracker's solver, so it also guards a tracker whose
every solve fails.
"""

# No ``from __future__ import annotations``: the configuration loader reads SupervisorSettings'
# field types at run time.
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.model import Rectangle, VehicleParams, checks, f_rear_batch
from wl_drake.planning import point_clearances

STOP_REASONS = ("", "predicted clearance below the stop margin", "non-finite measurement")
"""Why the supervisor stopped (index 0: it did not)."""
STOP_FIELDS = ("stopped", "t", "x_r", "y_r", "theta", "gamma", "predicted_clearance_m", "reason")
"""The entries of the ``stop`` state and output."""


@dataclass
class SupervisorSettings:
    """The safety supervisor's rule and its stopping model."""

    enabled: bool = True
    """Insert the supervisor between the tracker and the plant."""
    stop_margin: float = 0.3
    """Smallest predicted clearance of the axle points to any obstacle before a stop (m)."""
    reaction_s: float = 0.4
    """How long the command is assumed to act before braking starts (s): the tracker period plus
    the drivetrain's reaction."""
    brake_time_constant_s: float = 1.0
    """Time constant of the speed's decay when braking (s): the speed loop's 1/kp plus the drivetrain lag."""
    brake_deceleration: float = 2.0
    """Largest deceleration assumed when braking (m/s^2)."""
    prediction_step_s: float = 0.05
    """Step of the predicted stopping manoeuvre (s)."""
    check_delay_s: float = 1e-3
    """Delay of the check after each tracker update (s), so that it judges the command just issued."""

    def validate(self) -> None:
        checks.in_range(self, "stop_margin", 0.0, 5.0)
        checks.in_range(self, "reaction_s", 0.0, 5.0)
        checks.positive(self, "brake_time_constant_s", "brake_deceleration", "prediction_step_s", "check_delay_s")


@dataclass
class SafeStop:
    """A stop of the supervisor: when, where, and why."""

    t: float
    """Time of the stop (s)."""
    pose: tuple[float, float, float, float]
    """Measured [x_r, y_r, theta, gamma] at the stop."""
    predicted_clearance_m: float
    """The predicted clearance that triggered it (m; NaN for a bad measurement)."""
    reason: str


def predicted_clearance(x0, v0: float, u_cmd, obstacles: list[Rectangle], p: VehicleParams,
                        s: SupervisorSettings) -> float:
    """Smallest clearance (m) of the axle points over the stopping manoeuvre from ``x0``, ``v0``."""
    if not obstacles:
        return math.inf
    dt = s.prediction_step_s
    x = np.array(x0, dtype=float)
    v = float(v0)
    v_cmd, gdot_cmd = float(u_cmd[0]), float(u_cmd[1])
    states = [x.copy()]
    t = 0.0
    while t < s.reaction_s - 1e-12 or abs(v) > 1e-3:
        if t < s.reaction_s - 1e-12:
            dv = float(np.clip(v_cmd - v, -p.a_max * dt, p.a_max * dt))
            gdot = gdot_cmd
        else:
            dv = -math.copysign(min(abs(v) / s.brake_time_constant_s, s.brake_deceleration) * dt, v)
            gdot = 0.0
        u = np.array([[v, gdot]])
        x = x + dt * f_rear_batch(x[None], u, p)[0]
        x[3] = float(np.clip(x[3], -p.gamma_max, p.gamma_max))
        v += dv
        t += dt
        states.append(x.copy())
        if t > 60.0:  # a speed that never decays is a bug in the settings, not a reason to hang
            break
    return float(point_clearances(np.array(states), p, obstacles).min())


class SafetySupervisor(LeafSystem):
    """Inputs ``state``, ``speed`` (measured) and ``u_cmd`` (the tracker's [v_ref, gdot_cmd]); outputs
    ``u_cmd``, ``v_ref`` and ``articulation_rate_cmd`` (the approved command, as the tracker's ports)
    and ``stop`` (:data:`STOP_FIELDS`)."""

    def __init__(self, obstacles: list[Rectangle], vehicle: VehicleParams, period: float,
                 settings: SupervisorSettings | None = None):
        super().__init__()
        self.obstacles, self.vehicle = list(obstacles), vehicle
        self.settings = s = settings or SupervisorSettings()
        self._state_port = self.DeclareVectorInputPort("state", 4)
        self._speed_port = self.DeclareVectorInputPort("speed", 1)
        self._cmd_port = self.DeclareVectorInputPort("u_cmd", 2)
        self._approved = self.DeclareDiscreteState(BasicVector(np.zeros(2)))
        self._stop = self.DeclareDiscreteState(BasicVector(np.zeros(len(STOP_FIELDS))))
        self.DeclarePeriodicDiscreteUpdateEvent(period, s.check_delay_s, self._check)
        held = {self.discrete_state_ticket(self._approved)}
        self.DeclareVectorOutputPort("u_cmd", 2, lambda c, o: o.SetFromVector(self._held(c)), prerequisites_of_calc=held)
        self.DeclareVectorOutputPort("v_ref", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[0]),
                                     prerequisites_of_calc=held)
        self.DeclareVectorOutputPort("articulation_rate_cmd", 1, lambda c, o: o.SetAtIndex(0, self._held(c)[1]),
                                     prerequisites_of_calc=held)
        self.DeclareStateOutputPort("stop", self._stop)

    def _held(self, context) -> np.ndarray:
        return context.get_discrete_state(self._approved).get_value()

    def safe_stop(self, context) -> SafeStop | None:
        """The stop recorded in this system's ``context``, or None."""
        v = context.get_discrete_state(self._stop).get_value()
        if v[0] < 0.5:
            return None
        return SafeStop(float(v[1]), tuple(float(a) for a in v[2:6]), float(v[6]), STOP_REASONS[int(v[7])])

    def _check(self, context, discrete_state):
        stop = context.get_discrete_state(self._stop).get_value()
        if stop[0] > 0.5:  # latched: stay stopped (replanning would release it)
            return
        x = self._state_port.Eval(context)
        v = float(self._speed_port.Eval(context)[0])
        u = self._cmd_port.Eval(context)
        if not math.isfinite(x.sum() + v):
            clearance, reason = math.nan, 2
        else:
            clearance = predicted_clearance(x, v, u, self.obstacles, self.vehicle, self.settings)
            reason = 1 if clearance < self.settings.stop_margin else 0
        if reason:
            discrete_state.get_mutable_vector(self._approved).SetFromVector([0.0, 0.0])
            discrete_state.get_mutable_vector(self._stop).SetFromVector(
                [1.0, context.get_time(), *x, clearance, float(reason)])
        else:
            discrete_state.get_mutable_vector(self._approved).SetFromVector(u)
