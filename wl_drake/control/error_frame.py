r"""Error coordinates of the trackers: the representation switch and the error dynamics.

Representation switch (paper Sec. 3.2)
--------------------------------------
Each QP uses one state representation, chosen from the sign of the mean planned
speed over the horizon window u*(k..k+N-1): front-axle state ``[x_f, y_f, theta, gamma]``
when the plan drives forward, rear-axle state when it reverses; the input is always
``[v, gdot]``. Tracking the leading axle is what keeps the trailing body on the path:
with the rear axle tracked while driving forward, a steering correction first swings
the rear axle the wrong way and the errors of the front body are not seen.

* At a cusp the window holds both directions; the mean speed picks the side with more
  motion in the window, so the switch happens a few knots before the planned cusp,
  when the window is dominated by the coming direction. Both representations describe
  the same vehicle, so the switch changes only which point the cost pulls to the path.
* At the switch between halves (t = N Ts) the window of half 1 ends at rest at the
  unloading pose (the horizon never looks into half 2); when the mean speed is zero
  the representation of the next moving knot (``direction``) is used.

Error dynamics (eq. 6-9): ``x_e(i+1) = A_i x_e(i) + B_i u_e(i)`` with ``A_i = I + Ts df/dx``,
``B_i = Ts df/du``, augmented with the prediction model of the actuators
(:mod:`wl_drake.model.actuators`: none, a first-order speed lag, or the identified model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.model import ActuatorModel, VehicleParams, rear_to_front, rear_to_front_point


@dataclass
class ErrorFrame:
    """A window expressed in the chosen representation, with the prediction model's states."""

    front: bool
    """True: front-axle representation; False: rear-axle."""
    x_nom: np.ndarray
    """Nominal states in the representation, (N+1, 4); theta unwrapped near the measurement."""
    x_meas: np.ndarray
    """Measured state in the representation, (4,)."""
    x_e0: np.ndarray
    """Initial error (4 + m,): x_meas - x_nom[0] (heading error wrapped to (-pi, pi]), then the
    actuator states' z_meas - z*(k)."""
    u_nom: np.ndarray
    """Nominal commands r* (N, 2) of the prediction model; the plan's inputs when it has no state."""
    u_lin: np.ndarray
    """The plan's inputs [v*, gdot*] (N, 2): the kinematic linearisation point."""
    actuator: ActuatorModel = field(default_factory=ActuatorModel.direct)
    """The prediction model of the half tracked."""
    z_nom: np.ndarray | None = None
    """Nominal actuator states z*(k..k+N) (N+1, m); None when m = 0."""
    w_offset: np.ndarray | None = None
    """The model's nominal output minus u* (N, 2) (a known input offset), or None when zero."""


class ErrorDynamics:
    """``A_i``, ``B_i`` of the error dynamics with the prediction model over K knots, built in place.

    With the kinematic Jacobians ``f_x``, ``f_w`` at the plan's knots (eq. 9) and the actuator model
    ``z+ = A_z z + B_z u``, ``w = C z + D u`` (:mod:`wl_drake.model.actuators`)::

        [x_e; z_e]+ = [[I + Ts f_x, Ts f_w C], [0, A_z]] [x_e; z_e] + [[Ts f_w D], [B_z]] u_e

    The constant blocks are set once; per call only the kinematic ones change. Use one instance
    per representation and model.
    """

    def __init__(self, K: int, Ts: float, actuator: ActuatorModel):
        m = actuator.m
        n = 4 + m
        self.Ts = Ts
        Az, Bz, self._C, self._D = actuator.matrices
        self.A, self.B = np.zeros((K, n, n)), np.zeros((K, n, 2))
        self.A[:, 4:, 4:], self.B[:, 4:, :] = Az, Bz
        self.dfdx, self.dfdu = np.zeros((K, 4, 4)), np.zeros((K, 4, 2))
        self._m = m
        self._direct = m == 0
        self._diag = np.arange(4)

    def __call__(self, jacobians, x: np.ndarray, u: np.ndarray, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at knots ``x`` (K, 4), ``u`` (K, 2) of ``jacobians`` (``model.jacobians_*``)."""
        jacobians(x, u, p, out=(self.dfdx, self.dfdu))
        Ts = self.Ts
        Ak = self.A[:, :4, :4]
        np.multiply(self.dfdx, Ts, out=Ak)
        # df/dx has a zero diagonal, so the identity is assigned, not added.
        Ak[:, self._diag, self._diag] = 1.0
        if self._direct:
            np.multiply(self.dfdu, Ts, out=self.B[:, :4, :])
        else:
            np.matmul(self.dfdu, Ts * self._C, out=self.A[:, :4, 4:])
            np.matmul(self.dfdu, Ts * self._D, out=self.B[:, :4, :])
        return self.A, self.B

    def input_offset(self, w_offset: np.ndarray | None) -> np.ndarray | None:
        """The affine term ``Ts f_w (w_model* - u*)`` (K, 4) of the latest call, or None."""
        if w_offset is None:
            return None
        # matmul broadcasts one held linearisation point (K = 1) over the horizon.
        return self.Ts * np.matmul(self.dfdu, w_offset[:, :, None])[:, :, 0]


def use_front(window: NominalWindow, settings: MpcSettings) -> bool:
    """The representation switch: True for the front-axle state."""
    if settings.representation != "switch":
        return settings.representation == "front"
    sum_v = float(window.u[:, 0].sum())
    if abs(sum_v) > 1e-9 * len(window.u):
        return sum_v > 0.0
    return bool(window.direction[0] > 0)


def _wrap(a: float) -> float:
    """A scalar angle wrapped to (-pi, pi] (:func:`~wl_drake.model.wrap_angle` for floats)."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def error_frame(
    window: NominalWindow,
    x_meas_rear: np.ndarray,
    settings: MpcSettings,
    p: VehicleParams,
    Ts: float = 0.2,
    v_meas: float | None = None,
    actuator: ActuatorModel | None = None,
    z_est: np.ndarray | None = None,
) -> ErrorFrame:
    """The window in the representation of :func:`use_front`, and the initial error.

    The actuator states start from ``z_est`` (an estimator's) when given, else from the nominal
    z*(k) with the modelled speed replaced by the measured ``v_meas``.
    """
    actuator = actuator or ActuatorModel.direct()
    front = use_front(window, settings)
    if not front:
        x_meas, x_nom = np.array(x_meas_rear, dtype=float), window.x.copy()
    elif window.x_front is not None:
        x_meas, x_nom = rear_to_front_point(x_meas_rear, p), window.x_front.copy()
    else:
        # The measurement converted with the window: one vectorised call.
        both = rear_to_front(np.vstack([x_meas_rear, window.x]).T, p).T
        x_meas, x_nom = both[0], both[1:]
    # Shift the nominal heading by whole turns so that theta errors are wrapped.
    d = float(x_meas[2] - x_nom[0, 2])
    turns = d - _wrap(d)
    if turns != 0.0:
        x_nom[:, 2] += turns
    u = window.u
    m = actuator.m
    if m == 0:
        return ErrorFrame(front, x_nom, x_meas, x_meas - x_nom[0], u, u, actuator)
    if window.u_ref is not None:
        u_nom, z_nom, w_offset = window.u_ref, window.z_nom, window.w_offset
    else:
        u_nom, z_nom, w = actuator.nominal(np.vstack([u, window.u_end]))
        w_offset = w - u if np.any(w - u) else None
    x_e0 = np.empty(4 + m)
    x_e0[:4] = x_meas - x_nom[0]
    if z_est is not None and np.all(np.isfinite(z_est)):
        x_e0[4:] = z_est - z_nom[0]
    else:
        x_e0[4:] = 0.0
        i = actuator.speed_index
        if i is not None and v_meas is not None and math.isfinite(v_meas):
            x_e0[4 + i] = float(v_meas) - z_nom[0, i]
    return ErrorFrame(front, x_nom, x_meas, x_e0, u_nom, u, actuator, z_nom, w_offset)
