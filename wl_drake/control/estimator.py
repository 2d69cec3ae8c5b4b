r"""A disturbance estimator for offset-free tracking: an extended Kalman filter at the tracker period.

The filter's state is the machine's pose, the prediction model's actuator states and three
constant disturbances (:mod:`wl_drake.control.disturbance`)::

    xi = [x_r, y_r, theta, gamma | z (m) | d_lat, d_theta, d_v]

Prediction over one period Ts with the command applied during it, u = [v_ref, gdot_cmd]
(the actuator model of :mod:`wl_drake.model.actuators`, the payload state from the half)::

    w = C z + D u,  v = w_0 + d_v
    p+ = p + Ts f_rear(p, [v, w_1]) + Ts [-sin(theta) d_lat, cos(theta) d_lat, d_theta, 0]
    z+ = A z + B u,   d+ = d  (a random walk in the filter)

Measurement: the measured pose and speed, ``y = [p, C_v z + D_v u]``: the speed sensor reads the
speed loop's speed, and ``d_v`` is what the machine moves beyond it (wheel slip, a tyre radius
error), seen only in the pose. A sample that is
not finite (a sensor dropout) skips the correction. The Jacobians are the model's analytic
ones (:func:`~wl_drake.model.jacobians_rear`).

Its output ``estimate`` = [z, d] is the filter's corrected estimate at the current sample,
computed from the state and the inputs (so the tracker updating at the same instant sees this
sample, not the last one); the periodic update stores the same. Everything that evolves lives
in the Context.
"""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from wl_drake.control.disturbance import ND, rear_disturbance_rates
from wl_drake.control.preview import locate, payload_index
from wl_drake.model import ActuatorModel, VehicleParams, checks, f_rear_batch, jacobians_rear, wrap_angle

ESTIMATORS = ("auto", "none", "kf")
"""``estimator.kind``: 'kf' (this filter), 'none', or 'auto' (the plant's default, its
:class:`~wl_drake.plants.PlantSpec`'s ``estimator``: 'kf' on the high-fidelity and multibody plants)."""


@dataclass
class EstimatorSettings:
    """The disturbance estimator (``--estimator``) and its noise model (standard deviations)."""

    kind: str = "auto"
    """'kf', 'none', or 'auto': 'kf' on the high-fidelity and multibody plants, 'none' on the kinematic plant."""
    process_std: list[float] = field(default_factory=lambda: [0.01, 0.01, 0.003, 0.003], metadata={"length": 4})
    """Per-step process noise of the pose [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    actuator_std: float = 0.05
    """Per-step process noise of each actuator state (its units: m/s, m/s^2, rad/s)."""
    disturbance_std: list[float] = field(default_factory=lambda: [0.01, 0.003, 0.02], metadata={"length": 3})
    """Per-step random walk of [d_lat (m/s), d_theta (rad/s), d_v (m/s)]: how fast they may change."""
    measurement_std: list[float] = field(
        default_factory=lambda: [0.02, 0.02, 0.005, 0.005, 0.05], metadata={"length": 5}
    )
    """Measurement noise of [x_r (m), y_r (m), theta (rad), gamma (rad), v (m/s)]."""
    initial_disturbance_std: list[float] = field(default_factory=lambda: [0.05, 0.02, 0.1], metadata={"length": 3})
    """Prior standard deviation of the disturbances at the start (their prior mean is zero)."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.one_of(self, "kind", ESTIMATORS)
        checks.positive(self, "actuator_std")
        for name in ("process_std", "disturbance_std", "measurement_std", "initial_disturbance_std"):
            values = np.asarray(getattr(self, name), float)
            if not np.all(np.isfinite(values)) or np.any(values <= 0.0):
                raise ValueError(f"{name}: standard deviations must be finite and > 0, got {getattr(self, name)!r}")

    def resolved(self, plant_default: str) -> str:
        """'kf' or 'none': :attr:`kind`, or with 'auto' the plant's default (``plant_default``, 'kf' or
        'none', from its :class:`~wl_drake.plants.PlantSpec`)."""
        if self.kind != "auto":
            return self.kind
        if plant_default not in ("kf", "none"):
            raise ValueError(f"estimator: a plant's default must be 'kf' or 'none', got {plant_default!r}")
        return plant_default


class DisturbanceEstimator(LeafSystem):
    """EKF of the pose, the actuator states and the disturbances (module docstring).

    Inputs ``state`` (measured [x_r, y_r, theta, gamma]), ``speed`` (measured), ``u_cmd`` (the command
    applied to the machine), optionally ``plan`` (the plan in force, whose half gives the payload state);
    output ``estimate`` = [z (m), d_lat, d_theta, d_v].
    ``actuators``: the prediction model of each half; ``half_duration``: the time (s) at which the
    second half (empty machine) starts, the plan's ``half_end(0)``.
    """

    def __init__(
        self,
        actuators: tuple[ActuatorModel, ActuatorModel],
        vehicle: VehicleParams,
        Ts: float,
        half_duration: float,
        settings: EstimatorSettings | None = None,
    ):
        super().__init__()
        s = self.settings = settings or EstimatorSettings()
        self.actuators, self.vehicle, self.Ts, self.half_duration = actuators, vehicle, Ts, half_duration
        m = self.m = actuators[0].m
        n = self.n = 4 + m + ND
        self._Q = np.diag(np.concatenate([s.process_std, np.full(m, s.actuator_std), s.disturbance_std]) ** 2)
        self._R = np.diag(np.asarray(s.measurement_std, float) ** 2)
        self._P0 = np.diag(
            np.concatenate([s.measurement_std[:4], np.full(m, s.actuator_std), s.initial_disturbance_std]) ** 2
        )
        self._state = self.DeclareVectorInputPort("state", 4)
        self._speed = self.DeclareVectorInputPort("speed", 1)
        self._u = self.DeclareVectorInputPort("u_cmd", 2)
        # Optional: the plan in force (a working shift's cycles); unconnected, ``half_duration`` splits the run.
        self._plan_port = self.DeclareAbstractInputPort("plan", AbstractValue.Make(object()))
        # [xi (n), P (n x n), initialised (1)]
        self._filter = self.DeclareDiscreteState(BasicVector(np.zeros(n + n * n + 1)))
        self._corrected = self.DeclareCacheEntry(
            "corrected filter",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(0)), calc=self._calc),
            {self.all_sources_ticket()},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(Ts, 0.0, self._update)
        self.DeclareVectorOutputPort("estimate", m + ND, self._output)

    def _model(self, context) -> ActuatorModel:
        t = context.get_time()
        if self._plan_port.HasValue(context):  # the half of the plan in force tells the payload state
            plan = self._plan_port.Eval(context)
            return self.actuators[payload_index(plan, locate(plan, t)[0])]
        return self.actuators[0 if t < self.half_duration - 1e-9 else 1]

    def _calc(self, context, value) -> None:
        value.set_value(self.corrected(context))

    def corrected(self, context) -> np.ndarray:
        """The filter vector [xi, P, 1] after this sample's prediction and correction."""
        n = self.n
        store = context.get_discrete_state(self._filter).get_value()
        y = np.append(self._state.Eval(context), self._speed.Eval(context))
        u = np.asarray(self._u.Eval(context), float)
        model = self._model(context)
        if store[-1] < 0.5:  # the first sample: start from the measurement
            xi = np.zeros(n)
            if not np.all(np.isfinite(y)):
                return store.copy()
            xi[:4] = y[:4]
            if model.speed_index is not None:
                xi[4 + model.speed_index] = y[4]
            return np.concatenate([xi, self._P0.ravel(), [1.0]])
        xi, P = store[:n], store[n : n + n * n].reshape(n, n)
        xi, P = self._predict(xi, P, u, model)
        if np.all(np.isfinite(y)):
            xi, P = self._correct(xi, P, y, u, model)
        return np.concatenate([xi, P.ravel(), [1.0]])

    def _predict(self, xi, P, u, model: ActuatorModel):
        m, Ts, p = self.m, self.Ts, self.vehicle
        A, B, C, D = model.matrices
        pose, z, d = xi[:4], xi[4 : 4 + m], xi[4 + m :]
        w = C @ z + D @ u
        w_eff = np.array([w[0] + d[2], w[1]])
        f = f_rear_batch(pose[None], w_eff[None], p)[0]
        fx, fw = (j[0] for j in jacobians_rear(pose[None], w_eff[None], p))
        th = pose[2]
        nxt = np.empty_like(xi)
        nxt[:4] = pose + Ts * (f + rear_disturbance_rates(np.array([th]), d)[0])
        nxt[4 : 4 + m] = A @ z + B @ u
        nxt[4 + m :] = d
        F = np.eye(self.n)
        F[:4, :4] += Ts * fx
        F[0, 2] -= Ts * math.cos(th) * d[0]
        F[1, 2] -= Ts * math.sin(th) * d[0]
        F[:4, 4 : 4 + m] = Ts * fw @ C
        F[:4, 4 + m] = Ts * np.array([-math.sin(th), math.cos(th), 0.0, 0.0])
        F[2, 4 + m + 1] += Ts
        F[:4, 4 + m + 2] = Ts * fw[:, 0]
        F[4 : 4 + m, 4 : 4 + m] = A
        return nxt, F @ P @ F.T + self._Q

    def _correct(self, xi, P, y, u, model: ActuatorModel):
        m, n = self.m, self.n
        _, _, C, D = model.matrices
        H = np.zeros((5, n))
        H[:4, :4] = np.eye(4)
        H[4, 4 : 4 + m] = C[0]
        y_hat = np.append(xi[:4], C[0] @ xi[4 : 4 + m] + D[0] @ u)
        r = y - y_hat
        r[2] = wrap_angle(r[2])
        S = H @ P @ H.T + self._R
        K = np.linalg.solve(S, H @ P).T
        xi = xi + K @ r
        I_KH = np.eye(n) - K @ H
        P = I_KH @ P @ I_KH.T + K @ self._R @ K.T  # Joseph form: stays symmetric positive definite
        return xi, P

    def _update(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector(self._filter).SetFromVector(self._corrected.Eval(context))

    def _output(self, context, output) -> None:
        filt = self._corrected.Eval(context)
        output.SetFromVector(filt[4 : self.n])

    def disturbance(self, context) -> np.ndarray:
        """The current estimate [d_lat, d_theta, d_v]."""
        return self._corrected.Eval(context)[4 + self.m : self.n]
