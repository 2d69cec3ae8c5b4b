r"""The ``tyre`` mode: a brush tyre with relaxation applying each wheel's horizontal tyre forces.

Drake's point contact carries the vertical load only (its friction is set to ~0); this system computes
the longitudinal and lateral forces per wheel from the MultibodyPlant's sampled outputs and applies
them through the plant's ``applied_spatial_force`` input. Per wheel, with its pose (axle y_B), its
spatial velocity (omega, v at the wheel centre B_o) and its point contact (point C, normal n pointing
into the wheel, force f on the wheel)::

    N    = f . n                                        vertical load, from the contact results
    e_x  = (y_B x n) / |y_B x n|,   e_y = n x e_x        tyre heading and its left, on the ground
    v_C  = v + omega x (p_C - p_Bo)                      velocity of the tread at C
    v_sx = v_C . e_x,   v_sy = v_C . e_y,   V = |v . e_x|   slip velocities, rolling speed

Tread deflections (u, w) (m), the stretched-string relaxation model (Pacejka, *Tyre and Vehicle
Dynamics*, ch. 7), stepped exactly over the period h with the slip velocities held::

    du/dt = -v_sx - V u / sigma_x,     dw/dt = -v_sy - V w / sigma_y
    u[k+1] = a u[k] - h phi v_sx,      a = exp(-h V / sigma),  phi = (1 - a) sigma / (h V)  (phi = 1 at V = 0)

In steady slip k_x u = C_kappa kappa (kappa = -v_sx / V) and k_y w = -C_alpha tan(alpha)
(tan(alpha) = v_sy / V), the linear tyre with the stiffnesses::

    C_kappa = c_x N,   C_alpha = c_alpha N_ref (N / N_ref)^e,   k_x = C_kappa / sigma_x,   k_y = C_alpha / sigma_y

At standstill (V = 0) the deflections are springs on the slip velocities: nothing divides by V, and
with zero commands nothing creeps. Force, the brush model with a parabolic pressure distribution
(Pacejka ch. 3) on the resultant of the deflections' forces and a carcass damping on their rates::

    F_lin = [k_x u[k+1] + c_x (u[k+1] - u[k]) / h,  k_y w[k+1] + c_y (w[k+1] - w[k]) / h]
    s     = |F_lin| / (mu N)
    F     = (F_lin / s) mu N (s - s^2 / 3 + s^3 / 27)     (s < 3; mu N beyond: full sliding)
    c_x   = 2 zeta_x sqrt(k_x I / r^2),   c_y = 2 zeta_y sqrt(k_y N / g)

with the deflections brought back to the full-sliding limit |[k_x u, k_y w]| <= 3 mu N along the
force (:func:`sliding_return`), so that a sliding tyre does not wind up and its force opposes the
sliding, as Coulomb friction does. ``f = F_x e_x + F_y e_y`` acts on the wheel at C: it is applied at
the wheel centre with its moment (p_C - p_Bo) x f. Forces use the deflection after
this step's slip (u[k+1]), so the tread spring and the plant's velocity step form a semi-implicit
(symplectic) Euler step: stable for omega h < 2, ``TYRE_MAX_TIME_STEP``.

No algebraic loop: the inputs are the discrete plant's sampled outputs (poses, velocities, the last
step's contact results), which do not depend on its applied-force input.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ContactResults, ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from wl_drake.plants.highfidelity.params import GRAVITY
from wl_drake.plants.multibody.params import TyreParams

TYRE_OUTPUTS = ("u", "w", "F_x", "F_y", "N", "tau_x", "tau_y", "tau_z", "f_x", "f_y", "f_z")
"""Per-wheel entries of the ``tyre_state`` output, in this order: the deflections u[k+1], w[k+1] (m), the
forces F_x, F_y and the load N (N), then the spatial force applied at the wheel centre, world frame:
the moment (p_C - p_Bo) x f (N m) and f = F_x e_x + F_y e_y (N)."""
_SLIDING = 3.0  # s at which the parabolic-pressure brush slides over its whole contact length
_MIN_LOAD = 1.0  # N: below this the wheel is taken as off the ground (no force, no deflection)


def brush_factor(s: float) -> float:
    """|F| / (mu N) of the parabolic-pressure brush at the normalised linear force s = |F_lin| / (mu N)."""
    return s - s * s / 3.0 + s * s * s / 27.0 if s < _SLIDING else 1.0


def relaxation_step(
    deflection: float, slip_velocity: float, rolling_speed: float, sigma: float, period: float
) -> float:
    """d[k+1] = a d[k] - h phi v_s (module docstring): the exact step of dd/dt = -v_s - V d / sigma."""
    rate = period * rolling_speed / sigma
    if rate < 1e-9:  # standstill: the deflection integrates the slip velocity
        return deflection - period * slip_velocity
    a = math.exp(-rate)
    return a * deflection - (1.0 - a) * sigma * slip_velocity / rolling_speed


def sliding_return(u: float, w: float, k_x: float, k_y: float, limit: float) -> tuple[float, float]:
    """Deflections (u, w) brought back onto the full-sliding limit |[k_x u, k_y w]| <= ``limit``.

    The tread slides along the force (associated flow): the returned force is F = (I + lambda K)^-1 F_trial,
    K = diag(k_x, k_y), with lambda >= 0 such that |F| = limit. In steady sliding the force then opposes the
    slip velocity, as Coulomb friction does, whatever the ratio k_x / k_y; a plain rescaling of (u, w)
    would tilt it towards the stiffer direction.
    """
    f_x, f_y = k_x * u, k_y * w
    if f_x * f_x + f_y * f_y <= limit * limit:
        return u, w
    # g(lambda) = |F(lambda)|^2 - limit^2 is convex and decreasing: Newton's method from 0 rises to the root.
    lam = 0.0
    for _ in range(30):
        a, b = 1.0 / (1.0 + lam * k_x), 1.0 / (1.0 + lam * k_y)
        g = (f_x * a) ** 2 + (f_y * b) ** 2 - limit * limit
        if g <= 1e-9 * limit * limit:
            break
        lam += g / (2.0 * ((f_x * a) ** 2 * k_x * a + (f_y * b) ** 2 * k_y * b))
    return u / (1.0 + lam * k_x), w / (1.0 + lam * k_y)


def _cross(a, b) -> tuple[float, float, float]:
    # Plain floats: numpy's cross on 3-vectors costs ~20 us, most of this system's step.
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class Contact(NamedTuple):
    """One wheel's contact kinematics (module docstring), world frame."""

    slip_x: float
    """v_sx (m/s)."""
    slip_y: float
    """v_sy (m/s)."""
    rolling: float
    """V = |v . e_x| (m/s)."""
    load: float
    """N (N)."""
    radius: float
    """|p_C - p_Bo|, the loaded radius (m)."""
    heading: tuple[float, float, float]
    """e_x."""
    left: tuple[float, float, float]
    """e_y."""
    offset: tuple[float, float, float]
    """p_C - p_Bo."""


def contact_kinematics(axle, centre, omega, velocity, point, normal, load: float) -> Contact:
    """The slip velocities at the contact ``point`` of a wheel with spin ``axle`` (y_B), ``centre`` p_Bo, angular
    velocity ``omega`` and centre ``velocity``, on ground of ``normal`` (into the wheel), carrying ``load``."""
    e_x = _cross(axle, normal)
    size = math.sqrt(_dot(e_x, e_x))
    e_x = (e_x[0] / size, e_x[1] / size, e_x[2] / size)
    e_y = _cross(normal, e_x)
    r = (point[0] - centre[0], point[1] - centre[1], point[2] - centre[2])
    spin = _cross(omega, r)
    v_C = (velocity[0] + spin[0], velocity[1] + spin[1], velocity[2] + spin[2])
    return Contact(_dot(v_C, e_x), _dot(v_C, e_y), abs(_dot(velocity, e_x)), load, math.sqrt(_dot(r, r)), e_x, e_y, r)


def tyre_step(
    p: TyreParams, mu: float, wheel_axle_inertia: float, period: float, u: float, w: float, contact: Contact
) -> tuple[float, float, float, float]:
    """(u[k+1], w[k+1], F_x, F_y) of one tyre from its deflections ``u``, ``w`` and ``contact`` (module docstring)."""
    N = contact.load
    u_next = relaxation_step(u, contact.slip_x, contact.rolling, p.longitudinal_relaxation_length, period)
    w_next = relaxation_step(w, contact.slip_y, contact.rolling, p.lateral_relaxation_length, period)
    k_x = p.longitudinal_slip_stiffness * N / p.longitudinal_relaxation_length
    C_alpha = (
        p.cornering_coefficient
        * p.cornering_reference_load
        * (N / p.cornering_reference_load) ** p.cornering_load_exponent
    )
    k_y = C_alpha / p.lateral_relaxation_length
    capacity = mu * N
    u_next, w_next = sliding_return(u_next, w_next, k_x, k_y, _SLIDING * capacity)
    c_x = 2.0 * p.longitudinal_damping_ratio * math.sqrt(k_x * wheel_axle_inertia) / contact.radius
    c_y = 2.0 * p.lateral_damping_ratio * math.sqrt(k_y * N / GRAVITY)
    F_x = k_x * u_next + c_x * (u_next - u) / period
    F_y = k_y * w_next + c_y * (w_next - w) / period
    s = math.hypot(F_x, F_y) / capacity
    if s > 0.0:
        scale = brush_factor(s) / s
        F_x, F_y = F_x * scale, F_y * scale
    return u_next, w_next, F_x, F_y


class TyreForces(LeafSystem):
    """Brush tyres with relaxation (module docstring) as ``ExternallyAppliedSpatialForce`` on the wheels.

    Inputs ``body_poses``, ``body_spatial_velocities``, ``contact_results`` (the MultibodyPlant's);
    outputs ``spatial_forces`` (to the plant's ``applied_spatial_force`` input) and ``tyre_state``
    (:data:`TYRE_OUTPUTS` per wheel, wheel order). Discrete state: the deflections [u, w] per wheel.
    """

    def __init__(
        self, *, params: TyreParams, friction_coefficient: float, wheel_bodies, wheel_axle_inertia: float, period: float
    ):
        super().__init__()
        self._p, self._mu, self._period = params, friction_coefficient, period
        self._inertia = wheel_axle_inertia
        self._wheels = [int(body.index()) for body in wheel_bodies]
        # One force object per wheel, reused (set_value copies them): p_BoBq_B stays 0, the force acts at
        # the wheel centre with its moment.
        self._applied = []
        for body in wheel_bodies:
            force = ExternallyAppliedSpatialForce()
            force.body_index = body.index()
            self._applied.append(force)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._contacts = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        n = len(self._wheels)
        self._deflections = self.DeclareDiscreteState(2 * n)
        # Unrestricted, as the MultibodyPlant's own step (with sampled output ports): Drake computes every
        # unrestricted update of a step from the same context, so this one sees the plant state the
        # forces were computed from (a discrete update would see the stepped plant state) and reuses them.
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        depends = {self.xd_ticket(), self.all_input_ports_ticket()}
        self._state_port = self.DeclareVectorOutputPort(
            "tyre_state", len(TYRE_OUTPUTS) * n, self._calc_state, prerequisites_of_calc=depends
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
            prerequisites_of_calc=depends,
        )

    def set_rest(self, context) -> None:
        """Undeflected tyres (this system's own ``context``)."""
        context.get_mutable_discrete_state(self._deflections).SetFromVector(np.zeros(2 * len(self._wheels)))

    def _contacts_by_wheel(self, context) -> dict[int, tuple]:
        """{wheel body index: (p_C, n, N)} of the wheels in contact (n into the wheel, N = f . n)."""
        results = self._contacts.Eval(context)
        found = {}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            # nhat_BA_W points from B into A; contact_force() acts on B.
            nhat, force = info.point_pair().nhat_BA_W.tolist(), info.contact_force().tolist()
            if a in self._wheels:
                wheel, normal = a, nhat
            elif b in self._wheels:
                wheel, normal = b, [-c for c in nhat]
            else:
                continue
            found[wheel] = (info.contact_point().tolist(), normal, abs(_dot(force, nhat)))
        return found

    def _calc_state(self, context, output) -> None:
        old = context.get_discrete_state(self._deflections).value().tolist()
        poses, velocities = self._poses.Eval(context), self._velocities.Eval(context)
        contacts = self._contacts_by_wheel(context)
        values = []
        for i, body in enumerate(self._wheels):
            found = contacts.get(body)
            if found is None or found[2] < _MIN_LOAD:
                values += [0.0] * len(TYRE_OUTPUTS)
                continue
            X, V = poses[body].GetAsMatrix34().tolist(), velocities[body]
            contact = contact_kinematics(
                (X[0][1], X[1][1], X[2][1]),
                (X[0][3], X[1][3], X[2][3]),
                V.rotational().tolist(),
                V.translational().tolist(),
                *found,
            )
            u, w, F_x, F_y = tyre_step(
                self._p, self._mu, self._inertia, self._period, old[2 * i], old[2 * i + 1], contact
            )
            e_x, e_y = contact.heading, contact.left
            force = tuple(F_x * e_x[j] + F_y * e_y[j] for j in range(3))
            values += [u, w, F_x, F_y, contact.load, *_cross(contact.offset, force), *force]
        output.SetFromVector(values)

    def _calc_forces(self, context, output) -> None:
        values = self._state_port.Eval(context)
        width, forces = len(TYRE_OUTPUTS), []
        for i, force in enumerate(self._applied):
            row = values[width * i : width * (i + 1)]
            if row[4] == 0.0:  # off the ground
                continue
            force.F_Bq_W = SpatialForce(row[5:8], row[8:11])
            forces.append(force)
        output.set_value(forces)

    def _update(self, context, state) -> None:
        values = self._state_port.Eval(context)
        width = len(TYRE_OUTPUTS)
        new = [values[width * i + j] for i in range(len(self._wheels)) for j in (0, 1)]
        state.get_mutable_discrete_state().get_mutable_vector(self._deflections).SetFromVector(new)
