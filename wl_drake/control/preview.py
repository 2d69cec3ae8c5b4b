r"""The nominal window every tracker previews: the plan's knots over the horizon.

Time base (one cycle, :class:`~wl_drake.planning.Plan`): half 0 (pile -> truck) runs over
``[t0, t0 + N_0 Ts)``, half 1 (truck -> pile) over the next ``N_1 Ts`` (``N_h`` the half's own
knot count; ``t0 = 0`` and ``N_0 = N_1 = N`` for the offline plan); after that the machine rests
at the loading pose. Knot values are held over each ``Ts``. While tracking a half the
horizon never looks into the next one: past a half's last knot the nominal is that
half's final pose with zero input (the machine comes to rest at the unloading pose).

The payload a half is driven with (:func:`payload_index`) is the half's own: loaded on the haul
(pile -> truck, :data:`~wl_drake.planning.HALF_NAMES` [0]), empty on the way back and on a return to
the pile, its K-turn and the standstill while it is planned (:data:`~wl_drake.planning.RETURN_NAME`,
:data:`~wl_drake.planning.AHEAD_NAME`, :data:`~wl_drake.planning.HOLD_NAME`: plans of their own, whose
first half is not the haul); a half of another name by its index (the first loaded).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wl_drake.model import rear_to_front
from wl_drake.planning import AHEAD_NAME, HALF_NAMES, HOLD_NAME, RETURN_NAME, Plan

_EMPTY_HALVES = frozenset((*HALF_NAMES[1:], RETURN_NAME, AHEAD_NAME, HOLD_NAME))

_EPS = 1e-9  # guards floor(t / Ts) against round-off at update instants t = k Ts


@dataclass
class NominalWindow:
    """Planned states and inputs over a horizon, starting at the current knot.

    Its arrays are views of the plan: read them, do not write them. (Not a frozen
    dataclass: one is made per tracker step, and a frozen one is slower to make.)"""

    half: int
    """Index of the half being tracked (0 or 1)."""
    knot: int
    """Knot index k within the half at the window's start."""
    x: np.ndarray
    """Nominal states x*(k..k+H), shape (H+1, 4)."""
    u: np.ndarray
    """Nominal inputs u*(k..k+H-1), shape (H, 2)."""
    direction: np.ndarray
    """Planned driving direction of knots k..k+H-1 (+1 / -1), shape (H,)."""
    u_end: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """Nominal input u*(k+H) just past the window (zero past the end of the half)."""
    x_front: np.ndarray | None = None
    """``x`` in the front-axle representation, when a :class:`PlanPreview` precomputed it."""
    u_ref: np.ndarray | None = None
    """Nominal commands ``r*`` (H, 2) of the prediction model (:meth:`~wl_drake.model.ActuatorModel.nominal`),
    when a :class:`PlanPreview` with actuator models precomputed them."""
    z_nom: np.ndarray | None = None
    """Nominal actuator states z*(k..k+H) (H+1, m) under ``u_ref``."""
    w_offset: np.ndarray | None = None
    """The model's output under ``u_ref`` minus the plan's inputs, (H, 2); None where it is zero (an
    exact inversion): a known input offset of the prediction."""
    payload: int = 0
    """The half's payload as an index into the trackers' actuator models (:func:`payload_index`): 0
    loaded, 1 empty."""
    obstacles: list | None = None
    """The site's rectangles in force, when the tracker's ``obstacles`` input is connected (a working
    shift moves the truck every cycle); None: the core's own, given when it was built."""


def payload_index(plan: Plan, half: int) -> int:
    """0 when half ``half`` of ``plan`` is driven loaded, 1 when empty (module docstring): the order of
    :data:`~wl_drake.control.prediction_model.HALF_LOADED` and of the trackers' actuator models."""
    name = plan.halves[half].name
    if name == HALF_NAMES[0]:
        return 0
    return 1 if name in _EMPTY_HALVES else min(half, 1)


def locate(plan: Plan, t: float) -> tuple[int, int]:
    """(half, knot) of time ``t``; knot may exceed the last half's N past the end of the plan (a cycle's
    two halves, a return's one)."""
    local = t - plan.t0
    half = 0
    while half + 1 < len(plan.halves) and local >= plan.halves[half].N * plan.Ts - _EPS:
        local -= plan.halves[half].N * plan.Ts
        half += 1
    return half, max(0, math.floor(local / plan.Ts + _EPS))  # never before the half, within the guard


def nominal_window(plan: Plan, t: float, horizon: int) -> NominalWindow:
    """The nominal window of ``horizon`` steps starting at the knot of time ``t``."""
    half, k = locate(plan, t)
    h = plan.halves[half]
    N = h.N
    if k + horizon < N:  # the common case, inside the half: views of the plan
        return NominalWindow(
            half=half,
            knot=k,
            x=h.x[k : k + horizon + 1],
            u=h.u[k : k + horizon],
            direction=h.direction[k : k + horizon],
            u_end=h.u[k + horizon],
            payload=payload_index(plan, half),
        )
    idx = np.minimum(np.arange(k, k + horizon + 1), N)
    x = h.x[idx]
    u = h.u[idx[:-1]].copy()
    u[idx[:-1] >= N] = 0.0  # at rest past the end of the half
    direction = h.direction[idx[:-1]]
    return NominalWindow(
        half=half, knot=min(k, N), x=x, u=u, direction=direction, u_end=np.zeros(2), payload=payload_index(plan, half)
    )


class PlanPreview:
    """The windows of one plan for one horizon, as views of arrays made once.

    Each half is padded with ``horizon`` knots at rest at its final pose, so that every
    window (:func:`nominal_window`'s, value for value) is a slice. With a vehicle, the
    front-axle states are precomputed too, and with the prediction model of each half
    (``actuators``) its nominal commands, states and output offsets
    (:meth:`~wl_drake.model.ActuatorModel.nominal`): the per-step work of the trackers is then
    only what depends on the measurement. Everything here is the
    plan's, so LPV-, LTI- and NL-MPC draw on it alike.
    """

    def __init__(self, plan: Plan, horizon: int, vehicle=None, actuators: tuple | None = None):
        self.plan, self.horizon = plan, horizon
        H = horizon
        self._halves = []
        for h in plan.halves:
            N = h.N
            x = np.vstack([h.x, np.repeat(h.x[N : N + 1], H, axis=0)])
            u = np.vstack([h.u[:N], np.zeros((H + 1, 2))])
            d = np.concatenate([h.direction, np.repeat(h.direction[N : N + 1], H)])
            xf = rear_to_front(x.T, vehicle).T.copy() if vehicle is not None else None
            payload = payload_index(plan, len(self._halves))
            model = actuators[payload] if actuators is not None else None
            ur = z = offset = None
            if model is not None and model.m > 0:
                ur, z, w = model.nominal(u)
                offset = w - u[:-1]
                if not np.any(offset):
                    offset = None
            self._halves.append((x, u, d, xf, ur, z, offset, payload))

    def previews(self, plan: Plan) -> bool:
        """Whether this preview is of ``plan``: the same object, or a copy with the same timeline and knots
        (a copy made by the Context's state; the comparison costs a few microseconds)."""
        mine = self.plan
        if plan is mine:
            return True
        return (
            plan.t0 == mine.t0
            and plan.Ts == mine.Ts
            and len(plan.halves) == len(mine.halves)
            and all(
                np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and np.array_equal(a.direction, b.direction)
                for a, b in zip(plan.halves, mine.halves)
            )
        )

    def window(self, t: float) -> NominalWindow:
        """The window at time ``t`` (equal to ``nominal_window(plan, t, horizon)``)."""
        half, k = locate(self.plan, t)
        k = min(k, self.plan.halves[half].N)
        x, u, d, xf, ur, z, offset, payload = self._halves[half]
        H = self.horizon
        return NominalWindow(
            half=half,
            knot=k,
            x=x[k : k + H + 1],
            u=u[k : k + H],
            direction=d[k : k + H],
            u_end=u[k + H],
            x_front=None if xf is None else xf[k : k + H + 1],
            u_ref=None if ur is None else ur[k : k + H],
            z_nom=None if z is None else z[k : k + H + 1],
            w_offset=None if offset is None else offset[k : k + H],
            payload=payload,
        )


def reference_at(plan: Plan, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Held knot state and input at time ``t`` (the final pose at rest past each half)."""
    half, k = locate(plan, t)
    h = plan.halves[half]
    if k >= h.N:
        return h.x[h.N], np.zeros(2)
    return h.x[k], h.u[k]
