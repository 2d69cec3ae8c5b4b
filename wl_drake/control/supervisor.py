r"""The safety supervisor: between the tracker and the plant, it stops the machine rather than let
it come within the stop margin of the pile or the truck: its outline, or its three axle points.

At each tracker period, just after the tracker has issued its command, the supervisor predicts
the machine's outline (:mod:`wl_drake.model.outline`: its rear frame, front frame and bucket;
``collision_model: outline``) or its axle points (the rear axle, joint and front axle of the paper's point
model, ``collision_model: points``, :mod:`~wl_drake.control.supervisor_points`) from the
measured state under a stopping manoeuvre: the command held for ``reaction_s``, then braking to
rest with the articulation rate at zero::

    v(0) = v_meas,   dv/dt = a_cmd (t < reaction_s),   then  dv/dt = -sign(v) min(|v| / tau, a_brake)
    x(t) of eq. (1) under [v(t), gdot(t)],  gdot = gdot_cmd (t < reaction_s), then 0

where ``a_cmd`` moves v towards the commanded v_ref at the vehicle's a_max. A part's clearance is its
signed distance to the obstacles it must keep out of (:func:`~wl_drake.model.kept_clearances`: each
frame every obstacle, the bucket those it may not enter; the one collision rule). If a part's predicted
clearance ``min_t min_m sd(part(x(t)), O_m)`` falls below ``stop_margin`` and below its clearance now
(less ``closing_tolerance``: the command brings it closer), or the measurement is not
finite, the supervisor overrides: speed command 0 and articulation rate 0, latched to the end
of the run, or until a replan puts a new plan in force. Otherwise it passes the tracker's command through.

Until it stops, the supervisor passes the tracker's command straight through (direct feedthrough,
so a loop it never stops is the loop without it, up to the integrator's round-off: its check is one
more event time, up to 1e-5 m on the errors of a cycle); its decision runs ``check_delay_s``
after each tracker update so that it judges the command just issued (the unchecked command acts
for that 1 ms: 2 mm at 2 m/s). Once stopped, its outputs are zero from its latched state. The stop (time, pose, predicted clearance, reason) is kept in its state and published on
``stop`` (the loop logs it): a stop is never silent. With replanning (optional input ``revision``,
:class:`~wl_drake.control.replanner.PlanSource`), a new plan put in force releases the latch. It does not depend on the tracker's solver, so it also guards a tracker whose
every solve fails.
"""

# No ``from __future__ import annotations``: the configuration loader reads SupervisorSettings'
# field types at run time.
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from wl_drake.control import supervisor_points
from wl_drake.model import (
    Rectangle,
    VehicleParams,
    checks,
    clearance_bounds,
    euler_rollout,
    kept_clearances,
    kept_clearances_where,
    point_signed_distance_and_gradient,
)

STOP_REASONS = ("", "predicted clearance below the stop margin", "non-finite measurement")
"""Why the supervisor stopped (index 0: it did not)."""
COLLISION_MODELS = ("outline", "points")
"""What the supervisor measures (:attr:`SupervisorSettings.collision_model`)."""
STOP_FIELDS = ("stopped", "t", "x_r", "y_r", "theta", "gamma", "predicted_clearance_m", "reason")
"""The entries of the ``stop`` state and output."""


@dataclass
class SupervisorSettings:
    """The safety supervisor's rule and its stopping model."""

    enabled: bool = True
    """Insert the supervisor between the tracker and the plant."""
    stop_margin: float = 0.3
    """Smallest predicted clearance of an axle point before a stop (m; ``collision_model: points``)."""
    outline_stop_margin: float = 0.15
    """Smallest predicted clearance of a part of the outline (a frame to any obstacle, the bucket to one it
    may not enter) before a stop (m; ``collision_model: outline``). Below the points' 0.3 m because the
    planner keeps the frames 0.5 m from the obstacles (the points 1.0 m): at 0.3 m LPV-MPC from -0.5 m on
    the high-fidelity plant was stopped at the pile's corner on a plan it tracked (predicted 0.28 m, the
    frames 0.41 m away; 2026-12-23)."""
    stopping: str = "plant"
    """Whose stopping model the prediction uses: ``plant`` (the plant's own where its spec has one,
    :attr:`~wl_drake.plants.PlantSpec.stopping`, on a flat site: the kinematic plant's speed loop, the
    high-fidelity plant's speed loop and brakes; these settings on the others) or ``settings``
    (``reaction_s`` and ``brake_time_constant_s`` on every plant)."""
    reaction_s: float = 0.4
    """How long the command is assumed to act before braking starts (s): the tracker period plus
    the drivetrain's reaction (a plant without its own stopping model, or ``stopping: settings``)."""
    brake_time_constant_s: float = 1.0
    """Time constant of the speed's decay when braking (s): the speed loop's 1/kp plus the drivetrain lag
    (a plant without its own stopping model, or ``stopping: settings``)."""
    brake_deceleration: float = 2.0
    """Largest deceleration assumed when braking (m/s^2)."""
    prediction_step_s: float = 0.05
    """Step of the predicted stopping manoeuvre (s)."""
    closing_tolerance: float = 0.005
    """How much closer than now the manoeuvre must bring a part of the outline (m) for a stop below the margin:
    a command that keeps or opens the clearance of a machine already inside the margin is passed."""
    check_delay_s: float = 1e-3
    """Delay of the check after each tracker update (s), so that it judges the command just issued."""
    collision_model: str = "outline"
    """What keeps the stop margin: ``outline`` (the machine's frames, and the bucket from the obstacles it
    may not enter: :mod:`wl_drake.model.outline`) or ``points`` (the rear axle, joint and front axle of the
    paper's point model, :mod:`~wl_drake.control.supervisor_points`). The CLI's ``--collision-model`` sets
    it with the planner's: a plan of the point model takes a frame through the pile's corner, where the
    outline's supervisor would stop every cycle."""

    @property
    def margin(self) -> float:
        """The stop margin of the collision model in force (m)."""
        return self.stop_margin if self.collision_model == "points" else self.outline_stop_margin

    def validate(self) -> None:
        checks.in_range(self, "stop_margin", 0.0, 5.0)
        checks.in_range(self, "outline_stop_margin", 0.0, 5.0)
        checks.in_range(self, "reaction_s", 0.0, 5.0)
        checks.positive(self, "brake_time_constant_s", "brake_deceleration", "prediction_step_s", "check_delay_s")
        checks.in_range(self, "closing_tolerance", 0.0, 1.0)
        checks.one_of(self, "collision_model", COLLISION_MODELS)
        checks.one_of(self, "stopping", ("plant", "settings"))
        if self.brake_time_constant_s <= self.prediction_step_s:
            raise ValueError(
                f"brake_time_constant_s: must exceed prediction_step_s ({self.prediction_step_s:g} s), "
                f"got {self.brake_time_constant_s!r}"
            )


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


def predicted_clearance(
    x0, v0: float, u_cmd, obstacles: list[Rectangle], p: VehicleParams, s: SupervisorSettings
) -> float:
    """Smallest clearance (m) of the outline's parts over the stopping manoeuvre from ``x0``, ``v0``."""
    return float(clearance_course(x0, v0, u_cmd, obstacles, p, s).min())


def clearance_course(
    x0, v0: float, u_cmd, obstacles: list[Rectangle], p: VehicleParams, s: SupervisorSettings
) -> np.ndarray:
    """Clearances (m) of the outline's parts (:func:`~wl_drake.model.kept_clearances`) over the stopping
    manoeuvre, (K, 3): row 0 is now."""
    if not obstacles:
        return np.full((1, 3), math.inf)
    speeds, rates = stopping_profile(float(v0), float(u_cmd[0]), float(u_cmd[1]), p, s)
    return _course(np.asarray(x0, float), speeds, rates, obstacles, p, s)


def _course(
    x0: np.ndarray,
    speeds: np.ndarray,
    rates: np.ndarray,
    obstacles: list[Rectangle],
    p: VehicleParams,
    s: SupervisorSettings,
) -> np.ndarray:
    """The clearances (K, 3) along the rollout of ``speeds``, ``rates`` from ``x0``: the outline's parts, or the
    axle points (``collision_model: points``)."""
    if s.collision_model == "points":
        return supervisor_points.course(x0, speeds, rates, obstacles, p, s.prediction_step_s)
    return kept_clearances(euler_rollout(x0, speeds, rates, s.prediction_step_s, p), p, obstacles)


def stopping_profile(
    v0: float, v_cmd: float, gdot_cmd: float, p: VehicleParams, s: SupervisorSettings
) -> tuple[np.ndarray, np.ndarray]:
    """Speeds and articulation rates (K,) of the stopping manoeuvre at the prediction step dt, in closed form.

    Reaction (k dt < reaction_s): ``v_k = v0 + sign(d) min(|d|, k a_max dt)``, ``d = v_cmd - v0``, gdot = gdot_cmd.
    Braking (gdot = 0): ``|v|`` falls by ``a_brake dt`` per step while ``|v| > a_brake tau``, then by the
    factor ``1 - dt / tau`` per step, until ``|v| <= 1e-3`` m/s (the step rule of the module docstring,
    the geometric phase summed rather than looped: it is most of the manoeuvre's steps).
    """
    dt, tau, a = s.prediction_step_s, s.brake_time_constant_s, s.brake_deceleration
    n_react = 0
    t = 0.0
    while t < s.reaction_s - 1e-12:  # the same float sequence as the step rule
        n_react += 1
        t += dt
    d = v_cmd - v0
    k = np.arange(n_react + 1)
    v_react = v0 + math.copysign(1.0, d) * np.minimum(abs(d), k * p.a_max * dt)
    vb = float(v_react[-1])
    sign, speed = math.copysign(1.0, vb), abs(vb)
    n_lin = max(0, math.ceil((speed - a * tau) / (a * dt))) if speed > a * tau else 0
    lin = speed - a * dt * np.arange(n_lin)
    start = speed - a * dt * n_lin
    ratio = 1.0 - dt / tau
    if start > 1e-3 and 0.0 < ratio < 1.0:
        n_geo = math.ceil(math.log(1e-3 / start) / math.log(ratio))
        geo = start * ratio ** np.arange(n_geo)
    else:
        geo = np.array([start]) if start > 1e-3 else np.zeros(0)
    v = np.concatenate([v_react[:-1], sign * lin, sign * geo])
    rates = np.zeros(len(v))
    rates[:n_react] = gdot_cmd
    return v, rates


def part_reaches(
    gamma0: float, speeds: np.ndarray, rates: np.ndarray, p: VehicleParams, dt: float
) -> tuple[float, float, float]:
    """Bounds (m) on how far any point of each part of the outline (rear frame, front frame, bucket) moves
    over the manoeuvre (speeds, rates at step ``dt``).

    The rear axle's path is ``D = dt sum |v|``; eq. (1) bounds the heading's turn by
    ``Theta = (D sin(g_lim) + L_f G) / (L_r cos(g_lim) + L_f)``, ``G = dt sum |gdot|``, g_lim =
    max(gamma_max, |gamma0|) (the rollout's limit). A point of the rear frame, within
    ``R = hypot(max(rear_overhang, L_r), width / 2)`` of the rear axle, moves at most ``D + R Theta``; the
    joint at most ``D + L_r Theta``, and a point of the front frame (within ``hypot(L_f + front_overhang,
    width / 2)`` of the joint) or of the bucket (``hypot(L_f + bucket_reach, bucket_width / 2)``) at most
    ``D + L_r Theta + R (Theta + G)`` with its R. A box's signed distance to a fixed box falls by no more
    than the largest displacement of its points, so no part's clearance falls by more than its bound.
    """
    limit = max(p.gamma_max, abs(gamma0))
    D = dt * float(np.abs(speeds).sum())
    G = dt * float(np.abs(rates).sum())
    turn = (D * math.sin(limit) + p.L_f * G) / (p.L_r * math.cos(limit) + p.L_f)
    joint = D + p.L_r * turn
    return (
        D + math.hypot(max(p.rear_overhang, p.L_r), 0.5 * p.width) * turn,
        joint + math.hypot(p.L_f + p.front_overhang, 0.5 * p.width) * (turn + G),
        joint + math.hypot(p.L_f + p.bucket_reach, 0.5 * p.bucket_width) * (turn + G),
    )


def _clearance_now(x, p: VehicleParams, obstacles: list[Rectangle]) -> list[float]:
    """:func:`~wl_drake.model.clearance_bounds` of the one rear-axle state ``x``, its smallest over the obstacles
    per part (rear frame, front frame, bucket), in scalar arithmetic (this runs at every check; numpy's
    per-call overhead would be most of its cost): lower bounds on the parts' clearances, valid where they
    are >= 0. The centres are those of :func:`~wl_drake.model.part_boxes`."""
    x_r, y_r, theta, gamma = (float(a) for a in x[:4])
    cr, sr, cf, sf = math.cos(theta), math.sin(theta), math.cos(theta + gamma), math.sin(theta + gamma)
    x_j, y_j = x_r + p.L_r * cr, y_r + p.L_r * sr
    rear = 0.5 * (p.L_r - p.rear_overhang)
    front = 0.5 * (p.L_f + p.front_overhang)
    bucket = p.L_f + 0.5 * (p.front_overhang + p.bucket_reach)
    parts = (  # centre, axis, half extents, a frame
        (x_r + rear * cr, y_r + rear * sr, cr, sr, 0.5 * (p.L_r + p.rear_overhang), 0.5 * p.width, True),
        (x_j + front * cf, y_j + front * sf, cf, sf, front, 0.5 * p.width, True),
        (
            x_j + bucket * cf,
            y_j + bucket * sf,
            cf,
            sf,
            0.5 * (p.bucket_reach - p.front_overhang),
            0.5 * p.bucket_width,
            False,
        ),
    )
    lowest = [math.inf] * len(parts)
    for k, (px, py, ux, uy, hx, hy, frame) in enumerate(parts):
        for o in obstacles:
            if frame or not o.bucket_may_enter:
                d, gx, gy = point_signed_distance_and_gradient(px, py, o)
                lowest[k] = min(lowest[k], d - hx * abs(gx * ux + gy * uy) - hy * abs(gy * ux - gx * uy))
    return lowest


def decide(
    x0, v0: float, u_cmd, obstacles: list[Rectangle], p: VehicleParams, s: SupervisorSettings
) -> tuple[bool, float]:
    """The supervisor's decision at one check: (stop, predicted clearance (m)) by :func:`must_stop`.

    A broad phase first: when a lower bound on every part's clearance now (:func:`_clearance_now`), less
    its :func:`part_reaches`, is at or above the stop margin (:attr:`SupervisorSettings.margin`), no part can come below it over the manoeuvre, the
    rule cannot fire, and the rollout is skipped (the clearance returned is then that lower bound). Along
    the rollout, the exact clearances (:func:`~wl_drake.model.kept_clearances_where`) are taken only for the
    (state, part, obstacle) triples whose bound (:func:`~wl_drake.model.clearance_bounds`) is below the
    margin, and for every pair now: a triple at or above it cannot bring a part below the margin, and
    where the rule fires a part's smallest clearance is at one of those triples. Both are exact: they
    change no decision.
    """
    if not obstacles:
        return False, math.inf
    speeds, rates = stopping_profile(float(v0), float(u_cmd[0]), float(u_cmd[1]), p, s)
    x0 = np.asarray(x0, float)
    if s.collision_model == "points":  # the broad phase on the axle points, then the whole rollout
        reach = supervisor_points.reach_bound(x0[3], speeds, rates, p, s.prediction_step_s)
        lower = supervisor_points.clearance_now(x0, p, obstacles) - reach
        if lower >= s.margin:
            return False, lower
        course = _course(x0, speeds, rates, obstacles, p, s)
        return must_stop(course, s), float(course.min())
    reach = part_reaches(x0[3], speeds, rates, p, s.prediction_step_s)
    lower = min(now - r for now, r in zip(_clearance_now(x0, p, obstacles), reach))
    if lower >= s.margin:
        return False, lower
    states = euler_rollout(x0, speeds, rates, s.prediction_step_s, p)
    bounds = clearance_bounds(states, p, obstacles)  # (K, 3, M)
    near = bounds < s.margin
    if not near.any():
        return False, float(bounds.min())
    near[0] = np.isfinite(bounds[0])  # now, every pair: the rule compares with it
    course = kept_clearances_where(states, p, obstacles, near)
    far = bounds[~near]
    return must_stop(course, s), float(min(course.min(), far.min() if far.size else math.inf))


def must_stop(course: np.ndarray, s: SupervisorSettings) -> bool:
    """The rule: some part of the outline is predicted below the stop margin and closer than it is now.

    A machine already inside the margin whose command keeps or opens every part's clearance is
    let go (it is leaving); any part the command brings closer than the margin stops it.
    """
    lowest = course.min(axis=0)
    return bool(np.any((lowest < s.margin) & (lowest < course[0] - s.closing_tolerance)))


class SafetySupervisor(LeafSystem):
    """Inputs ``state``, ``speed`` (measured) and ``u_cmd`` (the tracker's [v_ref, gdot_cmd]), optionally
    ``revision`` and ``obstacles`` (the plan source's: a new plan releases a stop; the site in force); outputs
    ``u_cmd``, ``v_ref`` and ``articulation_rate_cmd`` (the approved command, as the tracker's ports),
    ``hold`` (1 while a stop is latched: the speed controller's standstill brake) and ``stop``
    (:data:`STOP_FIELDS`)."""

    def __init__(
        self,
        obstacles: list[Rectangle],
        vehicle: VehicleParams,
        period: float,
        settings: SupervisorSettings | None = None,
    ):
        super().__init__()
        self.obstacles, self.vehicle = list(obstacles), vehicle
        self.settings = s = settings or SupervisorSettings()
        self._state_port = self.DeclareVectorInputPort("state", 4)
        self._speed_port = self.DeclareVectorInputPort("speed", 1)
        self._cmd_port = self.DeclareVectorInputPort("u_cmd", 2)
        # Optional: the plan source's revision; a new plan in force releases a latched stop.
        self._revision_port = self.DeclareVectorInputPort("revision", 1)
        # Optional: the obstacles in force (the plan source's, which a working shift moves every cycle);
        # unconnected, the constructor's.
        self._obstacles_port = self.DeclareAbstractInputPort("obstacles", AbstractValue.Make([]))
        self._stop = self.DeclareDiscreteState(BasicVector(np.zeros(len(STOP_FIELDS))))
        self._latch_revision = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, s.check_delay_s, self._check)
        self.DeclareVectorOutputPort("u_cmd", 2, lambda c, o: o.SetFromVector(self._passed(c)))
        self.DeclareVectorOutputPort("v_ref", 1, lambda c, o: o.SetAtIndex(0, self._passed(c)[0]))
        self.DeclareVectorOutputPort("articulation_rate_cmd", 1, lambda c, o: o.SetAtIndex(0, self._passed(c)[1]))
        self.DeclareVectorOutputPort(
            "hold",
            1,
            lambda c, o: o.SetAtIndex(0, float(c.get_discrete_state(self._stop).get_value()[0] > 0.5)),
            prerequisites_of_calc={self.discrete_state_ticket(self._stop)},
        )
        self.DeclareStateOutputPort("stop", self._stop)

    def _passed(self, context) -> np.ndarray:
        """The command let through: the tracker's, or zero while a stop is latched."""
        if context.get_discrete_state(self._stop).get_value()[0] > 0.5:
            return np.zeros(2)
        return self._cmd_port.Eval(context)

    def obstacles_in_force(self, context) -> list[Rectangle]:
        """The ``obstacles`` input when connected, else the constructor's."""
        return self._obstacles_port.Eval(context) if self._obstacles_port.HasValue(context) else self.obstacles

    def safe_stop(self, context) -> SafeStop | None:
        """The stop recorded in this system's ``context``, or None."""
        v = context.get_discrete_state(self._stop).get_value()
        if v[0] < 0.5:
            return None
        return SafeStop(float(v[1]), tuple(float(a) for a in v[2:6]), float(v[6]), STOP_REASONS[int(v[7])])

    def _check(self, context, discrete_state):
        stop = context.get_discrete_state(self._stop).get_value()
        revision = float(self._revision_port.Eval(context)[0]) if self._revision_port.HasValue(context) else 0.0
        if stop[0] > 0.5:  # latched: stay stopped until a replan puts a new plan in force
            if revision <= context.get_discrete_state(self._latch_revision).get_value()[0]:
                return
            discrete_state.get_mutable_vector(self._stop).SetAtIndex(0, 0.0)
        x = self._state_port.Eval(context)
        v = float(self._speed_port.Eval(context)[0])
        u = self._cmd_port.Eval(context)
        if not math.isfinite(x.sum() + v):
            clearance, reason = math.nan, 2
        else:
            stop_now, clearance = decide(x, v, u, self.obstacles_in_force(context), self.vehicle, self.settings)
            reason = 1 if stop_now else 0
        if reason:
            discrete_state.get_mutable_vector(self._stop).SetFromVector(
                [1.0, context.get_time(), *x, clearance, float(reason)]
            )
            discrete_state.get_mutable_vector(self._latch_revision).SetFromVector([revision])
