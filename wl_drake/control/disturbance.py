r"""The disturbance model the trackers predict with (offset-free tracking, issue 12).

Three constant disturbances act on the rear-axle kinematics (eq. 1), as a slipping, biased
machine shows them::

    x_r' = v cos(theta) - d_lat sin(theta),   y_r' = v sin(theta) + d_lat cos(theta),
    theta' = f_theta(x, v, gdot) + d_theta,   v = v_measured + d_v

``d_lat`` a lateral drift velocity of the rear axle (m/s, left positive), ``d_theta`` a yaw-rate
bias (rad/s), ``d_v`` the speed the machine makes beyond what its speed sensor (and so the speed
loop) reads (m/s: wheel slip, a tyre radius error). A
:class:`~wl_drake.control.estimator.DisturbanceEstimator` estimates them; the trackers carry the
estimate through the horizon as a known affine term of the error dynamics (Pannocchia &
Rawlings 2003; Maeder, Borrelli & Morari 2009), in the representation tracked: in front-axle
coordinates ``F(x) = x + h(theta, gamma)`` the rear-axle rates map through ``I + Dh``.
"""

from __future__ import annotations

import numpy as np

from wl_drake.optim import offset_jacobian

CRAB_MIN_SPEED = 0.3
"""Below this planned speed (m/s) no crab angle is targeted: a slow machine cannot cancel a drift by heading."""
MAX_TARGET_OFFSET = (0.3, 0.1)
"""Largest targeted heading and articulation offsets (rad): beyond them a disturbance is not cancelled in full."""
DISTURBANCE_NAMES = ("d_lat", "d_theta", "d_v")
"""The estimated disturbances: lateral drift (m/s), yaw-rate bias (rad/s), speed beyond the measured (m/s)."""
ND = len(DISTURBANCE_NAMES)


def rear_disturbance_rates(theta: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(K, 4) rates of the rear-axle state from ``d_lat`` and ``d_theta`` at headings ``theta`` (K,)."""
    rates = np.zeros((len(theta), 4))
    rates[:, 0] = -np.sin(theta) * d[0]
    rates[:, 1] = np.cos(theta) * d[0]
    rates[:, 2] = d[1]
    return rates


def affine_terms(
    offset: np.ndarray | None, d: np.ndarray | None, frame, dfdu: np.ndarray, p, Ts: float
) -> np.ndarray | None:
    """The affine term c (N, 4 + m) of the error dynamics: the model's input offset (``offset``, (N, 4))
    plus the disturbances ``d`` (``DISTURBANCE_NAMES``) over the frame's nominal knots; None if both are absent.

    ``dfdu`` (N or 1, 4, 2): the kinematic input Jacobians of the representation (the speed bias
    acts through their speed column); ``p``: the vehicle."""
    if offset is None and (d is None or not np.any(d)):
        return None
    N = len(frame.u_lin)
    c = np.zeros((N, 4 + frame.actuator.m))
    if offset is not None:
        c[:, :4] = offset
    if d is not None and np.any(d):
        x = frame.x_nom[:-1]
        rates = rear_disturbance_rates(x[:, 2], d)
        if frame.front:
            rates = rates + np.matmul(offset_jacobian(x, p), rates[:, :, None])[:, :, 0]
        c[:, :4] += Ts * rates
        c[:, :4] += Ts * d[2] * np.broadcast_to(dfdu[:, :, 0], (N, 4))
    return c


def steady_targets(d: np.ndarray | None, frame, dfdx: np.ndarray) -> np.ndarray | None:
    """Error targets (N, 4 + m) of knots 1..N under the disturbances: the state error at which the
    tracked point holds the path in steady state, so that the cost pulls to it rather than to zero
    (the targets of offset-free MPC; Pannocchia & Rawlings 2003).

    * A lateral drift is cancelled by crabbing: heading error ``-asin(d_lat / v*)`` (its sign
      follows the driving direction), when ``|v*| >= CRAB_MIN_SPEED``.
    * A yaw-rate bias is cancelled by articulation: ``gamma_e = -d_theta / (d theta' / d gamma)``
      from the kinematic Jacobian at the knot.

    ``dfdx`` (N or 1, 4, 4): the kinematic state Jacobians of the representation. None without a disturbance.
    """
    if d is None or not (d[0] or d[1]):
        return None
    N = len(frame.u_lin)
    target = np.zeros((N, 4 + frame.actuator.m))
    v = frame.u_lin[:, 0]
    fast = np.abs(v) >= CRAB_MIN_SPEED
    max_heading, max_gamma = MAX_TARGET_OFFSET
    target[fast, 2] = -np.arcsin(np.clip(d[0] / v[fast], -np.sin(max_heading), np.sin(max_heading)))
    gain = np.broadcast_to(dfdx[:, 2, 3], (N,))
    steer = np.abs(gain) > 1e-3
    target[steer, 3] = np.clip(-d[1] / gain[steer], -max_gamma, max_gamma)
    return target
