r"""Speed controller: the reference speed of the tracker becomes a traction force.

The paper (Sec. 4, Fig. 3) sends the LPV-MPC's ``v_ref`` to a Stanley-style speed
controller (Hoffmann et al., 2007) and leaves its details out. This one is a PI
controller on the speed error ``e = v_ref - v`` with a rolling-resistance feed-forward,
scaled by the mass so that the gains are accelerations::

    F_raw = m_ff (K_p e + K_i z) + F_ff(v_ref),   F_ff = c_rr m_ff g tanh(v_ref / v_s)
    F     = clip(F_raw, -F_max, F_max)
    zdot  = w e,   w = 1 unless F_raw saturates and e pushes it further (conditional integration)

With a point mass ``m vdot = F - c_rr m g tanh(v / v_s)`` whose mass and resistance
match the feed-forward, and the force unsaturated, the loop is
``vdot = K_p e + K_i z``, i.e. ``V / V_ref = (K_p s + K_i) / (s^2 + K_p s + K_i)``.
The zero at ``-K_i / K_p`` makes every PI step response overshoot; the defaults
(K_p = 2.0 1/s, K_i = 0.2 1/s^2) put it close to the slow pole so that its residue, and
hence the overshoot, is small (about 4 %) while the fast pole (about -1.9) gives a
5 % settling time of about 1.2 s. A larger K_i rejects disturbances (grade, model
error) faster but raises the overshoot; the speed loop's residual error is a
disturbance the trackers must absorb (paper Sec. 5.2).

Anti-windup by conditional integration: while ``|F_raw| > F_max`` and the error has
the sign of ``F_raw`` (integrating would push further into saturation) the integrator
is frozen, so after a large reference jump (e.g. +2.5 -> -2.5 m/s) it holds what it
held before the jump instead of accumulating the large error, and the speed does not
overshoot the new reference. Back-calculation (T_t = 0.2 s) was tried first and
rejected: with the proportional term alone beyond the limit (K_p |e| m_ff > F_max, as
in the reversal) it drives z to the opposite sign to pull ``F_raw`` back to the limit,
and that opposite integral then decays with the slow closed-loop pole (~ K_i / K_p), a
tail of several seconds below the new reference. The weight ``w`` fades from 1 to 0
over a band ``F_max .. F_max + windup_band`` rather than switching, so that ``zdot`` is
continuous (it is also continuous where e changes sign, since there ``e = 0``) and the
Simulator's error control is not forced into tiny steps at each saturation.

At ``v_ref = 0`` and ``z = 0`` at rest the command is exactly zero: the feed-forward
vanishes with ``tanh(0)``, so a parked machine is not pushed.

Standstill hold (input ``hold``, optional): while the safety supervisor holds a stop and the machine is
slower than ``hold_speed``, the service brake holds it, ``F = -m_ff K_hold v`` (clipped to the force
limit) with the integral frozen. The PI loop alone does not hold a machine on sloped, patchy ground: a
stopped high-fidelity machine crept 6.5 mm/s for 23 s under ``v_ref = 0`` (its integral, K_i = 0.2
1/s^2, too slow for the error), 2.8 cm nearer the pile than where it had come to rest. Above
``hold_speed`` the stop is the PI loop's, the decay the supervisor predicts. Unconnected (no
supervisor), the law above.
"""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.model import LongitudinalParams, checks

SPEED_LOOP_PERIOD_S = 0.01
"""Period of the machine's drivetrain controller that would run this loop (s): 100 Hz, the usual rate
of a drivetrain ECU. It bounds the gains (:data:`MAX_KP`, :data:`MAX_KI`)."""
MAX_KP = 2.0 / SPEED_LOOP_PERIOD_S
"""Largest K_p (1/s). The unsaturated loop is ``vdot = -K_p (v - v_ref)`` (module docstring); stepped at a
period h, by the machine's controller or by the simulator's explicit integrator, it is stable only for
K_p h < 2 (forward Euler; RK3's real-axis limit is 2.5). With h = :data:`SPEED_LOOP_PERIOD_S` that is
200 1/s, 100x the default; beyond it no machine could run the loop, and the simulator's steps shrink
as 1/K_p (K_p = 1e6 takes ~5e5 steps per simulated second: a run that crawls)."""
MAX_KI = MAX_KP**2
"""Largest K_i (1/s^2): the integral loop's natural frequency sqrt(K_i) within the same 2/h."""


# A subclass rather than a nested ``model`` field: the feed-forward model's fields keep their
# settings paths (``speed_controller.mass``, ...), which settings files and the refactoring guard use.
@dataclass
class SpeedControllerParams(LongitudinalParams):
    """Gains and limits of :class:`SpeedController`, and its feed-forward model.

    The inherited fields (``mass`` = m_ff, ``rolling_resistance``, ``gravity``, ``smoothing_speed``)
    are the point-mass model the controller assumes; it is the same type as the kinematic
    plant's truth model and has the same defaults. ``mass`` also scales the gains to forces.
    """

    kp: float = 2.0
    """Proportional gain K_p on the speed error, as an acceleration per speed (1/s)."""
    ki: float = 0.2
    """Integral gain K_i on the integrated speed error (1/s^2)."""
    force_max: float = 180e3
    """Largest |traction_cmd|, about the tractive force of a 20 t wheel loader (N)."""
    windup_band: float = 9000.0
    """Width of the force band above ``force_max`` over which integration fades out (N)."""
    hold_speed: float = 0.1
    """Below this speed (m/s) a stop the supervisor holds is held by the brake (module docstring)."""
    hold_gain: float = 100.0
    """K_hold (1/s): the brake's force per speed, as an acceleration; within :data:`MAX_KP`, so the
    simulator's steps stay the speed loop's (at 1 cm/s on a 20 t machine: 20 kN)."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        super().validate()
        checks.positive(self, "kp", "ki", "force_max", "windup_band", "hold_speed", "hold_gain")
        for name, bound, unit in (("kp", MAX_KP, "1/s"), ("ki", MAX_KI, "1/s^2"), ("hold_gain", MAX_KP, "1/s")):
            if getattr(self, name) > bound:
                raise ValueError(
                    f"{name}: must be <= {bound:g} {unit}, got {getattr(self, name)!r}: a speed loop run "
                    f"at {SPEED_LOOP_PERIOD_S:g} s is unstable beyond it (the simulation would crawl)"
                )

    def feed_forward(self, v_ref):
        """Rolling-resistance feed-forward ``F_ff = c_rr m_ff g tanh(v_ref / v_s)`` (N)."""
        return self.rolling_resistance_force(v_ref)


class SpeedController(LeafSystem):
    """PI speed controller with feed-forward and conditional-integration anti-windup.

    Inputs ``v_ref`` (m/s), ``speed`` (measured, m/s) and, optionally, ``hold`` (1 while the supervisor
    holds a stop); output ``traction_cmd`` (N). One continuous state, the integrated speed error z (m).
    See the module docstring for the control law.
    """

    def __init__(self, *, params: SpeedControllerParams | None = None):
        super().__init__()
        self.params = params or SpeedControllerParams()
        self.DeclareContinuousState(BasicVector([0.0]), 0, 0, 1)
        self._v_ref_port = self.DeclareVectorInputPort("v_ref", 1)
        self._speed_port = self.DeclareVectorInputPort("speed", 1)
        self._hold_port = self.DeclareVectorInputPort("hold", 1)
        self._traction_port = self.DeclareVectorOutputPort("traction_cmd", 1, self._calc_traction)

    def set_integral(self, context, z: float) -> None:
        """Set the integrated speed error z (m) in this system's own ``context``."""
        context.SetContinuousState([float(z)])

    def _holding(self, context, v: float) -> bool:
        """Whether the brake holds the machine (a held stop, slower than ``hold_speed``)."""
        held = self._hold_port.HasValue(context) and self._hold_port.Eval(context)[0] > 0.5
        return held and abs(v) < self.params.hold_speed

    def _forces(self, context) -> tuple[float, float, float, bool]:
        """(speed error e, unsaturated force F_raw, saturated force F, whether the brake holds)."""
        p = self.params
        v_ref = self._v_ref_port.Eval(context)[0]
        v = self._speed_port.Eval(context)[0]
        e = v_ref - v
        holding = self._holding(context, v)
        if holding:
            raw = -p.mass * p.hold_gain * v
        else:
            z = context.get_continuous_state_vector().GetAtIndex(0)
            raw = p.mass * (p.kp * e + p.ki * z) + float(p.feed_forward(v_ref))
        return e, raw, float(np.clip(raw, -p.force_max, p.force_max)), holding

    def DoCalcTimeDerivatives(self, context, derivatives):
        p = self.params
        e, raw, force, holding = self._forces(context)
        if holding:
            derivatives.get_mutable_vector().SetAtIndex(0, 0.0)  # the brake holds, the integral waits
            return
        weight = 1.0
        if e * raw > 0.0:  # integrating would push F_raw further out: fade out past the limit
            weight = float(np.clip(1.0 - (abs(raw) - p.force_max) / p.windup_band, 0.0, 1.0))
        zdot = weight * e
        derivatives.get_mutable_vector().SetAtIndex(0, zdot)

    def _calc_traction(self, context, output):
        output.SetAtIndex(0, self._forces(context)[2])
