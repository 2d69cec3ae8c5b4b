"""The planned loading cycle as data: two halves of knots, saved as ``plan.json``.

A :class:`Plan` is what the NL-MPC planner (:mod:`wl_drake.planning.planner`) produces and what
every tracker follows. It records the scenario it was made for (name and content
hash), so that a saved plan is never silently reused on another site, and it can be
re-verified against the scenario at any time (:func:`verify_half`): dynamics residuals
of eq. (3), endpoints, bounds, input rates, clearances and cusps.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from wl_drake import strict_json
from wl_drake.errors import UserError
from wl_drake.model import Rectangle, VehicleParams, assess_outline, axle_points, f_rear_batch, signed_distance
from wl_drake.planning.cusps import MOVING_SPEED, cusp_count, cusp_indices, driving_direction  # noqa: F401 - here too
from wl_drake.planning.outline_check import OutlineCheck, check_outline
from wl_drake.planning.plan_file import check_plan_document
from wl_drake.site import ConfigError, read_text
from wl_drake.site.scenario import DEFAULT_OUTLINE_SAFETY_DISTANCE


@dataclass
class PlanHalf:
    """One half of the cycle (pile -> truck or truck -> pile), ``N + 1`` knots."""

    name: str
    t: np.ndarray
    """Knot times local to the half (s), shape (N+1,)."""
    x: np.ndarray
    """Rear-axle states [x_r, y_r, theta, gamma], shape (N+1, 4)."""
    u: np.ndarray
    """Inputs [v, gdot], shape (N+1, 2); u[i] acts over [t_i, t_i + Ts)."""
    direction: np.ndarray
    """Driving direction per knot, +1 forward, -1 reverse (ints), shape (N+1,)."""
    solver: str = ""
    status: str = ""
    solve_time_s: float = 0.0
    iterations: int | None = None
    cost: float = 0.0
    min_clearance_m: float = 0.0
    """Smallest clearance of rear axle, joint and front axle to any obstacle (m)."""
    min_frame_clearance_m: float = 0.0
    """Smallest signed distance of a frame (rear or front, :mod:`wl_drake.model.outline`) to any obstacle
    at the knots (m; negative: inside)."""
    program_knots: tuple | None = field(default=None, repr=False, compare=False)
    """A free-time half's own solution before its resampling at Ts: (knot times (n+1,), states (n+1, 4),
    inputs (n+1, 2)). In memory only, not in plan files: a warm start from it starts at the program's
    optimum (:func:`~wl_drake.planning.free_time.warm_guess`)."""

    @property
    def N(self) -> int:
        return len(self.t) - 1

    @property
    def Ts(self) -> float:
        return float(self.t[1] - self.t[0])

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("program_knots")
        for k in ("t", "x", "u", "direction"):
            d[k] = np.asarray(getattr(self, k)).tolist()
        return d

    @staticmethod
    def from_dict(d: dict) -> PlanHalf:
        kw = dict(d)
        kw.pop("min_footprint_clearance_m", None)  # a plan written before the outline: reported only
        kw["t"] = np.asarray(d["t"], dtype=float)
        kw["x"] = np.asarray(d["x"], dtype=float).reshape(-1, 4)
        kw["u"] = np.asarray(d["u"], dtype=float).reshape(-1, 2)
        kw["direction"] = np.asarray(d["direction"], dtype=int)
        return PlanHalf(**kw)


@dataclass
class Plan:
    """The whole cycle: ``halves[0]`` pile -> truck, ``halves[1]`` truck -> pile.

    Timeline: half 0 runs over ``[t0, t0 + N_0 Ts)``, half 1 over the next ``N_1 Ts``, ``N_h`` the
    half's own knot count (``halves[h].N``). A plan of the offline planner has ``t0 = 0`` and both
    halves of the site's ``N``; a replan may lengthen a half, and a working shift starts each
    cycle's plan at the time the cycle starts, with halves as long as each needs.
    """

    scenario: str
    scenario_sha256: str
    Ts: float
    N: int
    """The site's knot count per half (``planner.N``), what the plan was made with; a half's own is
    ``halves[h].N``."""
    vehicle: dict
    halves: list[PlanHalf] = field(default_factory=list)
    articulation_margin: float = 0.0
    """The planner's margin below gamma_max (rad): the plan keeps |gamma| <= gamma_max - margin."""
    t0: float = 0.0
    """Start of the plan's timeline (s): the time of half 0's first knot."""
    collision_model: str = "points"
    """What the plan keeps from the obstacles ('outline' or 'points', :class:`PlannerOptions`); a plan
    file without it is the paper's points."""
    timing: str = "fixed"
    """'fixed': both halves of the site's N; 'free': each half as long as it needs."""

    def half_start(self, half: int) -> float:
        """Time of half ``half``'s first knot (s); ``half_start(len(halves))`` is :attr:`end_time`."""
        return self.t0 + self.Ts * sum(h.N for h in self.halves[:half])

    def half_end(self, half: int) -> float:
        """Time of half ``half``'s last knot (s): where the machine stops (unloading, loading pose)."""
        return self.half_start(half + 1)

    @property
    def end_time(self) -> float:
        """Time of the last knot of the cycle (s)."""
        return self.half_start(len(self.halves))

    @property
    def half_duration(self) -> float:
        """Duration ``N Ts`` of each half (s) of a plan whose halves both have ``N`` knots.

        Raises ``ValueError`` when they do not (a lengthened half, a shift's cycle): use
        :meth:`half_start` / :meth:`half_end`, which hold for every plan.
        """
        if any(h.N != self.N for h in self.halves):
            raise ValueError(
                f"half_duration: the halves have {[h.N for h in self.halves]} knots, not N = {self.N} "
                f"each: use half_start/half_end"
            )
        return self.N * self.Ts

    def vehicle_params(self) -> VehicleParams:
        return VehicleParams(**self.vehicle)

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "scenario_sha256": self.scenario_sha256,
            "Ts": self.Ts,
            "N": self.N,
            "vehicle": dict(self.vehicle),
            "articulation_margin": self.articulation_margin,
            "halves": [h.to_dict() for h in self.halves],
            **({"t0": self.t0} if self.t0 else {}),  # plans on the offline timeline keep their files
            # the paper's plans keep their files too
            **({"collision_model": self.collision_model} if self.collision_model != "points" else {}),
            **({"timing": self.timing} if self.timing != "fixed" else {}),
        }

    def save(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(strict_json.dumps(self.to_dict(), indent=1))
        return path

    @staticmethod
    def from_dict(d: dict) -> Plan:
        return Plan(
            scenario=d["scenario"],
            scenario_sha256=d["scenario_sha256"],
            Ts=float(d["Ts"]),
            N=int(d["N"]),
            vehicle=dict(d["vehicle"]),
            halves=[PlanHalf.from_dict(h) for h in d["halves"]],
            articulation_margin=float(d.get("articulation_margin", 0.0)),  # plans before the option: 0
            t0=float(d.get("t0", 0.0)),
            collision_model=str(d.get("collision_model", "points")),
            timing=str(d.get("timing", "fixed")),
        )


def load_plan(path: str | os.PathLike, scenario=None) -> Plan:
    """Load ``plan.json``; with ``scenario`` given, refuse a plan made for another site and
    re-verify it against the site (:func:`verify_plan`: the checks ``plan`` runs, without the solver)."""
    path = Path(path)
    text = read_text(path, "plan file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise UserError(f"{path}: not a plan file (invalid JSON: {e.msg}, line {e.lineno})") from None
    try:
        check_plan_document(data, str(path))
    except ConfigError as e:
        raise UserError(f"{path}: not a plan file ({e.path + ': ' if e.path else ''}{e.problem})") from None
    try:
        plan = Plan.from_dict(data)
    except (KeyError, TypeError, ValueError, AttributeError) as e:  # pragma: no cover - checked above
        raise UserError(f"{path}: not a plan file ({e})") from None
    knots = [plan.N + 1] * 2 if plan.timing == "fixed" else [len(h.t) for h in plan.halves]
    if len(plan.halves) != 2 or any(
        h.x.shape != (n, 4) or h.u.shape != (n, 2) or h.t.shape != (n,) or n < 3 for h, n in zip(plan.halves, knots)
    ):
        raise UserError(f"{path}: not a plan file (expected two halves of N+1 = {plan.N + 1} knots)")
    if scenario is not None:
        if plan.scenario_sha256 != scenario.sha256():
            raise UserError(
                f"{path}: plan was made for scenario '{plan.scenario}' (sha256 {plan.scenario_sha256[:12]}...), "
                f"not for '{scenario.name}' (sha256 {scenario.sha256()[:12]}...); plan again with `wl-drake plan`"
            )
        problems = verify_plan(plan, scenario)
        if problems:
            raise UserError(
                f"{path}: the plan fails its re-verification against site '{scenario.name}': "
                f"{problems[0]}; plan again with `wl-drake plan`"
            )
    return plan


def verify_plan(plan: Plan, scenario) -> list[str]:
    """What is wrong with ``plan`` on ``scenario`` (empty when nothing): the sampling (Ts, N, knot
    times), the vehicle, finite knots, and per half :func:`verify_half` (dynamics residual of
    eq. 3, endpoints, input and articulation limits, input rates, clearance, one cusp)."""
    out = []
    if not (math.isfinite(plan.Ts) and plan.Ts == scenario.planner.Ts):
        out.append(f"Ts = {plan.Ts!r} s, the site's planner.Ts is {scenario.planner.Ts:g} s")
    if plan.timing not in ("fixed", "free") or plan.collision_model not in ("outline", "points"):
        out.append(f"timing {plan.timing!r} / collision model {plan.collision_model!r}: unknown")
    if plan.N != scenario.planner.N:
        out.append(f"N = {plan.N}, the site's planner.N is {scenario.planner.N}")
    if plan.vehicle != asdict(scenario.vehicle):
        out.append("its vehicle differs from the site's")
    if out:
        return out
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    for half, (start, goal) in zip(plan.halves, ends):
        arrays = (half.t, half.x, half.u)
        if not all(np.all(np.isfinite(a)) for a in arrays):
            out.append(f"{half.name}: non-finite knots")
            continue
        if np.abs(np.diff(half.t) - plan.Ts).max() > 1e-9 * plan.Ts:
            out.append(f"{half.name}: knot times are not spaced by Ts = {plan.Ts:g} s")
            continue
        check = verify_half(
            half,
            start,
            goal,
            scenario.vehicle,
            scenario.rectangles(),
            scenario.safety_distance,
            collision_model=plan.collision_model,
            outline_safety_distance=scenario.outline_safety_distance,
        )
        out += [f"{half.name}: {v}" for v in check.violations()]
    return out


def point_clearances(x: np.ndarray, p: VehicleParams, obstacles: list[Rectangle]) -> np.ndarray:
    """Clearance (m) of rear axle, joint, front axle: shape (K, 3), min over obstacles."""
    pts = np.stack(axle_points(x, p), axis=1)  # (K, 3, 2)
    if not obstacles:
        return np.full(pts.shape[:2], np.inf)
    return np.min(np.stack([signed_distance(pts, r) for r in obstacles]), axis=0)


def min_frame_clearance(x: np.ndarray, p: VehicleParams, obstacles: list[Rectangle]) -> float:
    """Smallest signed distance (m) of either frame of states ``x`` (K, 4) to any obstacle, by the outline
    (:func:`~wl_drake.model.assess_outline`); infinite without obstacles."""
    return assess_outline(x, p, obstacles).min_frame_clearance


@dataclass
class HalfCheck:
    """Invariants of a planned half; ``violations()`` lists what fails."""

    dynamics_residual: float
    """max |x_{i+1} - x_i - Ts f(x_i, u_i)|."""
    endpoint_error: float
    """max |x_0 - start|, |x_N - goal|, |u_0|, |u_N|."""
    bound_excess: float
    """Largest excess over |v|, |gdot|, |gamma| limits (<= 0 when held)."""
    rate_excess: float
    """Largest excess of |u_i - u_{i-1}| over [a_max, gddot_max] Ts (<= 0 when held)."""
    min_clearance: float
    safety_distance: float
    cusps: int
    reverse_first: bool
    clearance_shortfall: float = -math.inf
    """Largest shortfall of a knot's clearance below its floor, D or :func:`regain_floor` (<= 0: held)."""
    start_clearance: float | None = None
    """The start's clearance when the plan regains the safety distance from it; None otherwise."""
    collision_model: str = "points"
    """'points': the clearance fields above are checked; 'outline': :attr:`outline` instead."""
    outline: OutlineCheck | None = None
    """The outline at the knots and between them (:func:`~wl_drake.planning.outline_check.check_outline`)."""
    forward_only: bool = False
    """Forward without a cusp (a return to the pile); False: reverse first, one cusp (a cycle's half)."""

    def violations(self, tol_dyn=1e-6, tol_end=1e-6, tol_bound=1e-6, tol_clear=1e-3) -> list[str]:
        out = []
        if self.dynamics_residual > tol_dyn:
            out.append(f"dynamics residual {self.dynamics_residual:.2e} > {tol_dyn:g}")
        if self.endpoint_error > tol_end:
            out.append(f"endpoint error {self.endpoint_error:.2e} > {tol_end:g}")
        if self.bound_excess > tol_bound:
            out.append(f"state/input bound exceeded by {self.bound_excess:.2e}")
        if self.rate_excess > tol_bound:
            out.append(f"input-rate limit exceeded by {self.rate_excess:.2e}")
        points = self.collision_model == "points"
        if points and self.start_clearance is None and self.min_clearance < self.safety_distance - tol_clear:
            out.append(f"clearance {self.min_clearance:.3f} m < safety distance {self.safety_distance:g} m")
        if self.outline is not None:
            out += self.outline.problems
        if points and self.start_clearance is not None and self.clearance_shortfall > tol_clear:
            out.append(
                f"clearance {self.clearance_shortfall:.3f} m below the ramp from the start's "
                f"{self.start_clearance:.3f} m to the safety distance {self.safety_distance:g} m"
            )
        if self.forward_only and (self.cusps or self.reverse_first):
            out.append(f"{self.cusps} cusps{', reverses first' if self.reverse_first else ''} (expected forward only)")
        if not self.forward_only and self.cusps != 1:
            out.append(f"{self.cusps} cusps (expected exactly one)")
        if not self.forward_only and not self.reverse_first:
            out.append("does not reverse first")
        return out


REGAIN_KNOTS = 10
"""Knots over which a plan from a start inside the safety distance regains it (2 s at Ts = 0.2 s)."""


def regain_floor(start_clearance: float, safety_distance: float, N: int, knots: int = REGAIN_KNOTS) -> np.ndarray:
    """The clearance each knot 0..N must keep from a start ``start_clearance`` (m) inside the safety distance
    D: the start's at knots 0 and 1, a ramp to D over the next ``knots`` knots, then D. A machine that ended
    a few centimetres inside D could not plan otherwise: x_1 = x_0 at rest."""
    c0, D = float(start_clearance), float(safety_distance)
    # Knot 1 is knot 0 (x_1 = x_0 + Ts f(x_0, 0)): the ramp starts after it.
    ramp = np.minimum(np.maximum(np.arange(N + 1) - 1, 0) / knots, 1.0)
    return np.minimum(D, (c0 - 1e-3) + (D - c0 + 1e-3) * ramp) if c0 < D else np.full(N + 1, D)


def verify_half(
    half: PlanHalf,
    start,
    goal,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    *,
    start_clearance: float | None = None,
    collision_model: str = "points",
    outline_safety_distance: float = DEFAULT_OUTLINE_SAFETY_DISTANCE,
    forward_only: bool = False,
) -> HalfCheck:
    """Re-verify a planned half against the model and the site (no solver involved).

    ``start_clearance``: the half regains the safety distance (of the collision model) from a start this
    close to an obstacle (m; :func:`regain_floor`); None: every knot keeps the safety distance.
    ``collision_model``: 'points' checks the axle points' clearance against ``safety_distance``;
    'outline' the outline at the knots and between them against ``outline_safety_distance``
    (:func:`~wl_drake.planning.outline_check.check_outline`). ``forward_only``: :attr:`HalfCheck.forward_only`."""
    x, u, Ts = half.x, half.u, half.Ts
    defects = x[1:] - x[:-1] - Ts * f_rear_batch(x[:-1], u[:-1], p)
    end = max(
        np.abs(x[0] - np.asarray(start)).max(),
        np.abs(x[-1] - np.asarray(goal)).max(),
        np.abs(u[0]).max(),
        np.abs(u[-1]).max(),
    )
    bound = max(
        (np.abs(u[:, 0]) - p.v_max).max(), (np.abs(u[:, 1]) - p.gdot_max).max(), (np.abs(x[:, 3]) - p.gamma_max).max()
    )
    rate = (np.abs(np.diff(u, axis=0)) - p.input_rate_max * Ts).max()
    per_knot = (
        point_clearances(x, p, obstacles).reshape(len(x), -1).min(axis=1) if obstacles else np.full(len(x), np.inf)
    )
    clear = float(per_knot.min())
    floor = (
        regain_floor(start_clearance, safety_distance, len(x) - 1)
        if start_clearance is not None
        else np.full(len(x), safety_distance)
    )
    return HalfCheck(
        dynamics_residual=float(np.abs(defects).max()),
        endpoint_error=float(end),
        bound_excess=float(bound),
        rate_excess=float(rate),
        min_clearance=clear,
        safety_distance=safety_distance,
        cusps=cusp_count(u[:, 0]),
        reverse_first=bool(driving_direction(u[:, 0])[0] < 0),
        clearance_shortfall=float(np.max(floor - per_knot)) if obstacles else -math.inf,
        start_clearance=start_clearance,
        collision_model=collision_model,
        outline=None
        if collision_model == "points"
        else _outline(half, p, obstacles, outline_safety_distance, start_clearance),
        forward_only=forward_only,
    )


def _outline(half: PlanHalf, p, obstacles, distance: float, start_clearance: float | None) -> OutlineCheck:
    floor = regain_floor(start_clearance, distance, len(half.x) - 1) if start_clearance is not None else None
    return check_outline(half.t, half.x, half.u, p, obstacles, distance, floor=floor)
