r"""The trackers' prediction model of the machine's actuators: from the commands to the kinematics.

The kinematic model (eq. 1-3) is driven by ``w = [v, gdot]``, the speed of the rear axle and the
articulation rate. The trackers command ``u = [v_ref, gdot_cmd]``: the speed loop and the
articulation servo stand between the two. Their model is a discrete linear system at the
tracker period Ts, with state ``z`` (m entries)::

    z(i+1) = A z(i) + B u(i),        w(i) = C z(i) + D u(i)

built per channel (speed, articulation), block-diagonal:

* ``none``: ``w = u`` (m = 0; the paper's model);
* a first-order lag of time constant tau: ``z+ = (1 - alpha) z + alpha u``, ``w = z``,
  ``alpha = 1 - exp(-Ts / tau)`` (m = 1);
* the identified second-order speed loop ``K w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)``
  (:class:`~wl_drake.model.identified.SpeedLoopModel`), zero-order-hold discretised exactly,
  state ``[v, v']`` (m = 2). Its dead time (0-0.02 s on the shipped plant, a tenth of Ts) is
  left out: a delay of a fraction of a period has no exact finite-state ZOH form, and below
  Ts / 10 it changes the one-step response by under 2 % (docs/results.md).

Nominal commands (:meth:`ActuatorModel.nominal`): the commands ``r*`` under which the model's
output follows the plan's ``u*``. A first-order channel is inverted exactly,
``r*(i) = w*(i) + (w*(i+1) - w*(i)) / alpha``; a second-order one by regularised least
squares over the half (an exact inversion of a sampled second-order system rings through its
sampling zero), leaving a small residual ``w_model* - u*`` that the trackers carry as a known
input offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from wl_drake.model.identified import PayloadStateModel, SpeedLoopModel

_INVERSION_SMOOTHING = 1e-3
"""Weight of the squared command increments against the squared output error in the least-squares
inversion of a second-order channel ((m/s)^2 per (m/s)^2): small, so the output follows the plan
to about 1 cm/s, large enough to damp the ringing of the sampling zero."""


def expm(m: np.ndarray) -> np.ndarray:
    """exp(m) of a small matrix by scaling and squaring a Taylor series.

    ``scipy.linalg.expm`` would do, but on a loaded multi-core machine its BLAS calls cost ~10 ms
    each for a 4 x 4 (thread start-up), and identification evaluates it hundreds of times.
    """
    norm = float(np.abs(m).sum(axis=1).max())
    squarings = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    a = m / 2.0**squarings
    result, term = np.eye(len(m)), np.eye(len(m))
    for k in range(1, 14):
        term = term @ a / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


@dataclass(frozen=True)
class Channel:
    """One SISO channel ``z+ = a z + b u, w = c z + d u`` (a: (m, m), b: (m,), c: (m,), d)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    lag: bool = False
    """A unit-gain first-order lag (``a = 1 - b``): inverted in closed form."""

    @property
    def m(self) -> int:
        return len(self.b)

    @staticmethod
    def direct() -> Channel:
        return Channel(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0)

    @staticmethod
    def first_order(tau: float, Ts: float) -> Channel:
        if tau <= 0.0:
            return Channel.direct()
        alpha = 1.0 - math.exp(-Ts / tau)
        return Channel(np.array([[1.0 - alpha]]), np.array([alpha]), np.array([1.0]), 0.0, lag=True)

    @staticmethod
    def second_order(model: SpeedLoopModel, Ts: float) -> Channel:
        wn, zeta, K = model.natural_frequency, model.damping, model.gain
        Ac = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
        Bc = np.array([0.0, K * wn * wn])
        # Zero-order hold: exp([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, 1]].
        block = np.zeros((3, 3))
        block[:2, :2], block[:2, 2] = Ac, Bc
        e = expm(block * Ts)
        return Channel(e[:2, :2].copy(), e[:2, 2].copy(), np.array([1.0, 0.0]), 0.0)

    def response_matrix(self, K: int) -> np.ndarray:
        """G (K, K): ``w = G r`` from z(0) = 0 (lower triangular)."""
        G = np.zeros((K, K))
        G[np.arange(K), np.arange(K)] = self.d
        z = self.b.copy()  # z(1) after a unit command at 0
        for lag in range(1, K):
            G[np.arange(lag, K), np.arange(K - lag)] = self.c @ z
            z = self.a @ z
        return G

    def nominal(self, w_star: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands r* (K,) and states z* (K + 1, m) from rest for the target outputs w*(0..K).

        ``w_star`` has K + 1 entries (one past the last command: a first-order channel needs it).
        """
        K = len(w_star) - 1
        if self.m == 0:
            return w_star[:-1].copy(), np.zeros((K + 1, 0))
        if self.lag:
            r = w_star[:-1] + (w_star[1:] - w_star[:-1]) / self.b[0]
            return r, w_star[:, None].copy()
        G = self.response_matrix(K + 1)[1:, :K]  # w(1..K) from r(0..K-1); w(0) = 0 at rest
        Dm = np.eye(K) - np.eye(K, k=-1)
        r = np.linalg.solve(G.T @ G + _INVERSION_SMOOTHING * Dm.T @ Dm, G.T @ w_star[1:])
        return r, self.simulate(r)

    def simulate(self, r: np.ndarray) -> np.ndarray:
        """States z(0..K) (K + 1, m) from rest under commands r (K,)."""
        z = np.zeros((len(r) + 1, self.m))
        for i, ri in enumerate(r):
            z[i + 1] = self.a @ z[i] + self.b * ri
        return z


@dataclass(frozen=True)
class ActuatorModel:
    """``z+ = A z + B u``, ``w = C z + D u`` with u = [v_ref, gdot_cmd], w = [v, gdot] (module docstring)."""

    speed: Channel
    articulation: Channel
    name: str = "none"

    @staticmethod
    def direct() -> ActuatorModel:
        """The paper's model: the kinematics driven by the commands themselves."""
        return ActuatorModel(Channel.direct(), Channel.direct(), "none")

    @staticmethod
    def lag(speed_tau: float, Ts: float, articulation_tau: float = 0.0) -> ActuatorModel:
        """First-order lags (s; 0: none) on the speed and the articulation rate."""
        return ActuatorModel(
            Channel.first_order(speed_tau, Ts), Channel.first_order(articulation_tau, Ts), f"lag {speed_tau:g} s"
        )

    @staticmethod
    def identified(model: PayloadStateModel, Ts: float, name: str = "identified") -> ActuatorModel:
        """The identified second-order speed loop and first-order articulation servo of one payload state."""
        return ActuatorModel(
            Channel.second_order(model.speed, Ts), Channel.first_order(model.articulation.time_constant, Ts), name
        )

    @property
    def m(self) -> int:
        """Dimension of z."""
        return self.speed.m + self.articulation.m

    @property
    def speed_index(self) -> int | None:
        """Index in z of the modelled speed (None when the speed is not a state)."""
        return 0 if self.speed.m else None

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A (m, m), B (m, 2), C (2, m), D (2, 2))."""
        ms, m = self.speed.m, self.m
        A, B, C = np.zeros((m, m)), np.zeros((m, 2)), np.zeros((2, m))
        A[:ms, :ms], A[ms:, ms:] = self.speed.a, self.articulation.a
        B[:ms, 0], B[ms:, 1] = self.speed.b, self.articulation.b
        C[0, :ms], C[1, ms:] = self.speed.c, self.articulation.c
        return A, B, C, np.diag([self.speed.d, self.articulation.d])

    def nominal(self, u_star: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For plan inputs u*(0..K) (K + 1, 2; the last one past the horizon of interest, zero at rest):
        commands r* (K, 2), states z* (K + 1, m) and the model's outputs w* (K, 2) under r*."""
        rv, zv = self.speed.nominal(u_star[:, 0])
        rg, zg = self.articulation.nominal(u_star[:, 1])
        r = np.column_stack([rv, rg])
        z = np.hstack([zv, zg])
        A, B, C, D = self.matrices
        w = z[:-1] @ C.T + r @ D.T
        return r, z, w

    def step(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """z(i+1) for rows z (K, m), u (K, 2)."""
        A, B, _, _ = self.matrices
        return z @ A.T + u @ B.T

    def output(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """w (K, 2) for rows z (K, m), u (K, 2)."""
        _, _, C, D = self.matrices
        return z @ C.T + u @ D.T
