r"""An example tracker plugin: the plan's inputs with a state-feedback correction (no optimisation).

Written against wl-drake's public contract only (``wl_drake.control``: :class:`TrackerCore`,
:class:`StepOutcome`, :class:`NominalWindow`), and registered by an entry point in this package's
``pyproject.toml``; wl-drake is not changed to run it.

The error of the measured rear-axle state from the window's first planned knot x*(k), in the planned
heading's frame: along ``e_s``, across ``e_n`` (left positive), heading ``e_theta`` and articulation
``e_gamma``. With the planned driving direction d = +-1 (from the window) the commands are

    v     = v*(k)     - k_s e_s
    gamma_des = gamma*(k) - k_n e_n - d k_theta e_theta
    gdot  = gdot*(k)  + k_gamma (gamma_des - gamma)

clipped to the machine's bounds. The lateral term does not flip with d: reversing, e_n grows with the
opposite sign of the heading error, and so does the heading's response to the articulation. A small
LQR-like law, the kind that a tracker plugin would replace with its own.
"""

from dataclasses import dataclass

import numpy as np

from wl_drake.control import NominalWindow, StepOutcome, TrackerCore

__all__ = ["FeedbackOptions", "FeedbackTracker"]


@dataclass
class FeedbackOptions:
    """The gains, read from ``trackers: {feedback: {...}}`` of a ``--settings`` file."""

    k_s: float = 0.5
    """Speed correction per metre of along-track error (1/s)."""
    k_n: float = 0.4
    """Articulation target per metre of cross-track error (rad/m)."""
    k_theta: float = 0.8
    """Articulation target per radian of heading error (-)."""
    k_gamma: float = 1.5
    """Articulation-rate correction per radian of articulation error (1/s)."""

    def validate(self) -> None:
        for name in ("k_s", "k_n", "k_theta", "k_gamma"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)!r}")


class FeedbackTracker(TrackerCore):
    """Plan feedforward plus state feedback (module docstring)."""

    name = "feedback"
    label = "Feedback"
    color = "#8c564b"
    Options = FeedbackOptions

    def __init__(self, settings, vehicle, Ts, *, options: FeedbackOptions | None = None, **extras):
        # ``extras`` (obstacles, actuators): what wl-drake passes and this tracker does not use beyond
        # what TrackerCore keeps.
        super().__init__(settings, vehicle, Ts, **extras)
        self.options = options or FeedbackOptions()

    def step(self, window: NominalWindow, x_meas, u_last, v_meas=None, *, warm_start=None, estimate=None):
        g, p = self.options, self.vehicle
        x_nom, u_nom = window.x[0], np.array(window.u, float)
        d = 1.0 if window.direction[0] >= 0 else -1.0
        e = np.asarray(x_meas, float) - x_nom
        c, s = np.cos(x_nom[2]), np.sin(x_nom[2])
        e_s, e_n = c * e[0] + s * e[1], -s * e[0] + c * e[1]
        e_theta = (e[2] + np.pi) % (2.0 * np.pi) - np.pi
        gamma_des = np.clip(x_nom[3] - g.k_n * e_n - d * g.k_theta * e_theta, -p.gamma_max, p.gamma_max)
        u0 = u_nom[0] + [-g.k_s * e_s, g.k_gamma * (gamma_des - x_meas[3])]
        u_nom[0] = np.clip(u0, [-p.v_max, -p.gdot_max], [p.v_max, p.gdot_max])
        # The rest of the sequence is the plan's: what the tracker's fallback shifts in after a failed step.
        return StepOutcome(u_seq=u_nom, success=True, status="Success", front=False)
