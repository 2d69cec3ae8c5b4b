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
``B_i = Ts df/du``, optionally augmented with a first-order speed lag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.model import VehicleParams, rear_to_front, rear_to_front_point


@dataclass
class ErrorFrame:
    """A window expressed in the chosen representation."""

    front: bool
    """True: front-axle representation; False: rear-axle."""
    x_nom: np.ndarray
    """Nominal states in the representation, (N+1, 4); theta unwrapped near the measurement."""
    x_meas: np.ndarray
    """Measured state in the representation, (4,)."""
    x_e0: np.ndarray
    """Initial error x_meas - x_nom[0], heading error wrapped to (-pi, pi]."""
    u_nom: np.ndarray
    """Nominal commands [v_ref*, gdot*] (N, 2); v_ref* = v* without a speed-lag model."""
    u_lin: np.ndarray
    """The plan's inputs [v*, gdot*] (N, 2): the kinematic linearisation point."""
    alpha: float = 0.0
    """Speed-lag factor 1 - exp(-Ts / speed_lag_s); 0 without the lag model."""


def speed_lag_alpha(settings: MpcSettings, Ts: float) -> float:
    """alpha of the speed-lag model (0 when it is off)."""
    return 1.0 - math.exp(-Ts / settings.speed_lag_s) if settings.models_speed_lag else 0.0


class ErrorDynamics:
    """``A_i = I + Ts df/dx``, ``B_i = Ts df/du`` (eq. 9) over K knots, built in place.

    With the speed lag (``alpha > 0``) the state gains the speed and the input is the speed
    command, as in :func:`wl_drake.optim.augment`. ``A`` and ``B`` live side by side in one buffer
    ``[A | B]`` of shape (K, n, n + 2), so that the kinematic ``df/du`` is one view of it
    (its speed column is column n - 1 of ``A`` with the lag, its rate column is column 1
    of ``B``) and the model's Jacobians are written straight into it
    (``jacobians_*(..., out=(dfdx, dfdu))``); the speed row and all structural zeros are
    set once. Use one instance per representation (their sparsity differs).
    """

    def __init__(self, K: int, Ts: float, alpha: float):
        n = 5 if alpha > 0.0 else 4
        self.Ts = Ts
        self._AB = AB = np.zeros((K, n, n + 2))
        self.A, self.B = AB[:, :, :n], AB[:, :, n:]
        self.dfdx = AB[:, :4, :4]
        self.dfdu = AB[:, :4, 4::2] if n == 5 else AB[:, :4, 4:6]
        # The speed row [0 0 0 0 1-alpha | alpha 0] before scaling by Ts (the whole buffer is
        # scaled at once: one contiguous product).
        self._speed_row = np.array([1.0 - alpha, alpha]) / Ts
        self._speed = AB[:, 4, 4:6] if n == 5 else None
        self._diag = np.arange(4)

    def __call__(self, jacobians, x: np.ndarray, u: np.ndarray, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at knots ``x`` (K, 4), ``u`` (K, 2) of ``jacobians`` (``model.jacobians_*``)."""
        jacobians(x, u, p, out=(self.dfdx, self.dfdu))
        if self._speed is not None:
            self._speed[...] = self._speed_row
        self._AB *= self.Ts
        # df/dx has a zero diagonal, so the identity is assigned, not added (the buffer is reused).
        self.dfdx[:, self._diag, self._diag] = 1.0
        return self.A, self.B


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


def error_frame(window: NominalWindow, x_meas_rear: np.ndarray, settings: MpcSettings, p: VehicleParams,
                Ts: float = 0.2, v_meas: float | None = None) -> ErrorFrame:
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
    alpha = speed_lag_alpha(settings, Ts)
    u = window.u
    if alpha > 0.0:
        if window.u_ref is not None:
            u_nom = window.u_ref
        else:
            u_nom = u.copy()
            u_nom[:-1, 0] += (u[1:, 0] - u[:-1, 0]) / alpha
            u_nom[-1, 0] += (window.u_end[0] - u[-1, 0]) / alpha
        v_star = float(u[0, 0])
        v0 = v_star if v_meas is None or not math.isfinite(v_meas) else float(v_meas)
        x_e0 = np.empty(5)
        x_e0[:4] = x_meas - x_nom[0]
        x_e0[4] = v0 - v_star
    else:
        u_nom, x_e0 = u, x_meas - x_nom[0]
    return ErrorFrame(front, x_nom, x_meas, x_e0, u_nom, u, alpha)
