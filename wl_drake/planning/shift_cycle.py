r"""Planning one cycle of a shift: from where the machine stands to this cycle's truck and back.

Half 0 runs from the measured pose (at rest, its articulation clipped to the planner's limit) to
the unloading pose of the truck where it stands; half 1 from there to the pile's loading pose.
Each half is the shortest that plans (:func:`~wl_drake.planning.shortest.plan_half_shortest`),
so a cycle takes as long as the machine needs; with ``ShiftSettings.speed_margin`` m, the shortest
under ``(1 - m) v_max`` and ``(1 - m) a_max`` (the machine's own limits when that does not plan),
which leaves the trackers speed to catch up. A cycle that does not plan is refused with the
planner's reason; a skipped cycle is then *confirmed*: planned once more from the nominal loading
pose with the iteration limit raised, and unreachable only when that fails too. With free time
(``cfg.timing == 'free'``) each half is one free-time solve per start of ``ShiftSettings.free_starts``
(:func:`best_free_half`), the fewest knots kept.

``min_duration_s``: each half no shorter than this (s). The pile -> truck half's is the boom's lift
time (issue 29, :mod:`wl_drake.model.work_cycle`): the machine does not reach the unloading pose
before the bucket is up. The search then starts at N >= ceil(T_min / Ts); a free-time half keeps
``sum_i h_i >= T_min`` and is resampled onto ceil(T / Ts) knots, so it lasts T_min at least.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from wl_drake.errors import PlanningError, raise_if_interrupted
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.plan import Plan
from wl_drake.planning.planner import HALF_NAMES, plan_half
from wl_drake.planning.shift_settings import ShiftSettings
from wl_drake.planning.shortest import plan_half_shortest
from wl_drake.site.truck import TruckPose, place_truck


@dataclass
class CyclePlan:
    """A cycle's plan, or why there is none."""

    plan: Plan | None
    scenario: object
    """The site with the truck where it stands this cycle (None when the pose itself is invalid)."""
    reason: str = ""
    """Why the cycle is skipped; empty when it planned."""
    confirmed_unreachable: bool = False
    """A skipped cycle whose truck does not plan from the nominal loading pose either (or cannot stand there)."""
    wall_time_s: float = 0.0
    attempts: int = 0
    knots: tuple = field(default_factory=tuple)
    """(N_0, N_1) of the plan."""
    latency_s: float = 0.0
    """Simulated time from the planning request to the plan (s; :mod:`~wl_drake.planning.shift_ahead`)."""
    wait_s: float = 0.0
    """Simulated time the machine stood waiting for this plan once the cycle was due (s)."""
    retried: bool = False
    """Whether the cycle was retried after the shortest-half search failed."""
    blocked_wall_s: float = 0.0
    """Wall time the shift's process waited for this plan from the worker (s): a measurement, not in the result."""
    starts: int = 1
    """Starts a free-time half was solved from, the most over the cycle's halves (``ShiftSettings.free_starts``)."""


def start_pose(x, scenario, cfg: PlannerOptions) -> np.ndarray:
    """The measured pose as a planning start: its articulation clipped to the planner's limit."""
    x = np.asarray(x, float).copy()
    limit = scenario.vehicle.gamma_max - cfg.articulation_margin
    x[3] = float(np.clip(x[3], -limit, limit))
    return x


def plan_shift_cycle(
    scenario,
    truck: TruckPose,
    start,
    t0: float,
    *,
    cfg: PlannerOptions,
    settings: ShiftSettings,
    n_start: tuple | None = None,
    warm: Plan | None = None,
    min_duration_s: tuple[float, float] = (0.0, 0.0),
) -> CyclePlan:
    """Plan the cycle to ``truck`` from ``start`` with its timeline at ``t0`` (module docstring).

    ``n_start``: the knot counts of the last cycle, where the search starts (the halves change little).
    ``cfg.timing == 'free'``: each half is one free-time solve instead of the search, started from
    ``warm``'s half when given (the last cycle's plan: its path moved with the truck).
    ``min_duration_s``: the shortest each half may be (s), the lift time for half 0 (module docstring):
    the search's first N, the free-time solve's ``sum h >= T_min``.
    """
    wall0 = time.perf_counter()
    try:
        placed = place_truck(scenario, truck)
    except ValueError as e:
        return CyclePlan(
            None,
            None,
            f"the truck cannot stand at ({truck.x:.2f}, {truck.y:.2f}, yaw {truck.yaw:.3f}): {e}",
            True,
            time.perf_counter() - wall0,
        )
    p, Ts, D = placed.vehicle, placed.planner.Ts, placed.safety_distance
    rects = placed.rectangles()
    n_max = int(round(settings.n_max_factor * placed.planner.N))
    search = replace(cfg, max_iterations=settings.search_iterations)
    ends = [
        (start_pose(start, placed, cfg), np.asarray(placed.unloading_pose, float)),
        (np.asarray(placed.unloading_pose, float), np.asarray(placed.loading_pose, float)),
    ]
    reach = p.v_max * n_max * Ts
    for name, (a, b) in zip(HALF_NAMES, ends):
        # No path is shorter than the straight line, and no half is faster than v_max over its
        # longest duration: a truck beyond that reach is unreachable without asking the planner.
        gap = float(np.hypot(*(b[:2] - a[:2])))
        if not gap <= reach:
            return CyclePlan(
                None,
                placed,
                f"truck at ({truck.x:.6g}, {truck.y:.6g}, yaw {truck.yaw:.3f}): {name} "
                f"spans {gap:.6g} m, beyond the {reach:.1f} m the machine covers at v_max "
                f"in the longest half ({n_max} knots of {Ts:g} s)",
                True,
                time.perf_counter() - wall0,
            )
    limits = speed_limits(p, settings.speed_margin)
    halves, attempts, starts = [], 0, 1
    for h, (name, (a, b)) in enumerate(zip(HALF_NAMES, ends)):
        # The half lasts N Ts: no fewer knots than cover its minimum duration (1e-9: T_min = k Ts exactly).
        n_min = min(n_max, max(_N_MIN, math.ceil(min_duration_s[h] / Ts - 1e-9)))
        try:
            if cfg.timing == "free":
                previous = warm.halves[h] if warm is not None else None
                found = best_free_half(
                    name,
                    a,
                    b,
                    Ts,
                    limits,
                    rects,
                    placed,
                    search,
                    previous,
                    settings.free_starts,
                    regain=h == 0,
                    t_min=min_duration_s[h],
                )
                starts = max(starts, found.starts)
            else:
                found = shortest_half(
                    name,
                    a,
                    b,
                    Ts,
                    limits,
                    rects,
                    D,
                    search,
                    n_max,
                    n_start[h] if n_start else None,
                    regain=h == 0,
                    outline=placed.outline_safety_distance,
                    n_min=n_min,
                )
        except PlanningError as e:
            raise_if_interrupted()  # an interrupt is not a truck pose that cannot be planned
            attempts += 1
            confirmed = not _plans_from_nominal(
                placed, h, n_max, replace(cfg, max_iterations=settings.confirm_iterations)
            )
            u = placed.unloading_pose
            where = (
                f"truck at ({truck.x:.2f}, {truck.y:.2f}, yaw {truck.yaw:.3f}), unloading pose ({u[0]:.2f}, "
                f"{u[1]:.2f}, theta {u[2]:.3f})"
            )
            if cfg.timing == "free":
                starts = max(starts, len(starts_applying(settings.free_starts, previous, cfg)))
            wall = time.perf_counter() - wall0
            return CyclePlan(None, placed, f"{where}: {e}", confirmed, wall, attempts, starts=starts)
        attempts += len(found.attempts)
        halves.append(found.half)
    plan = shift_plan(placed, halves, cfg, t0)
    knots = tuple(h.N for h in halves)
    return CyclePlan(plan, placed, "", False, time.perf_counter() - wall0, attempts, knots, starts=starts)


def speed_limits(p, margin: float) -> list:
    """The vehicle parameters a shift's half is planned under, in turn: ``margin`` (-) of ``v_max`` and
    ``a_max`` held back first, then the machine's own (a half that plans only at the limits still runs)."""
    return [replace(p, v_max=(1.0 - margin) * p.v_max, a_max=(1.0 - margin) * p.a_max), p] if margin > 0.0 else [p]


def shift_plan(placed, halves: list, cfg: PlannerOptions, t0: float) -> Plan:
    """The :class:`Plan` of a shift's ``halves`` on the placed site, its timeline at ``t0`` (s)."""
    return Plan(
        scenario=placed.name,
        scenario_sha256=placed.sha256(),
        Ts=placed.planner.Ts,
        N=placed.planner.N,
        vehicle=asdict(placed.vehicle),
        halves=halves,
        articulation_margin=float(cfg.articulation_margin),
        t0=float(t0),
        collision_model=cfg.collision_model,
        timing="free",  # the search's halves too are as long as they need
    )


class _Found:
    """A free-time half in the search's shape (one attempt per start)."""

    def __init__(self, half, starts: int = 1):
        self.half, self.attempts, self.starts = half, [half] * starts, starts


def starts_applying(starts, warm, cfg: PlannerOptions) -> list[str]:
    """The ``starts`` a half is solved from: ``warm`` only with a last half, ``relaxed`` only by the outline;
    ``cold`` when none of them applies."""
    applies = [s for s in starts if not (s == "warm" and warm is None)]
    return [s for s in applies if s != "relaxed" or cfg.collision_model == "outline"] or ["cold"]


def best_free_half(name, a, b, Ts, limits, rects, placed, cfg, warm, starts, *, regain, t_min=0.0):
    """The fewest-knot free-time half over ``starts`` (``ShiftSettings.free_starts``, in that order; a tie
    keeps the earlier): ``warm`` from the last cycle's half (skipped without one), ``cold`` from the
    search's guess, ``relaxed`` by the points first (their clearance, eq. 4) and then by the outline from
    that solution (only when ``cfg`` is the outline's). IPOPT is local: in the quarry's 20-cycle shift the
    warm chain alone planned 8 of the 20 cycles 13-17 knots longer than with the relaxed start beside it
    (docs/operation.md, eighth stop). A start whose guess does not plan goes on, within
    :func:`~wl_drake.planning.planner.plan_half`, from the search's guess and a second search; the relaxed
    start whose points' solve fails is the outline's from the search's guess (unless ``cold`` is a start
    already). Raises the first start's :class:`PlanningError` when none plans."""
    kw = dict(regain=regain, t_min=t_min)
    found, errors = [], []
    applying = starts_applying(starts, warm, cfg)
    for start in applying:
        try:
            guess = warm if start == "warm" else None
            if start == "relaxed":
                points = replace(cfg, collision_model="points")
                try:
                    guess = free_half(name, a, b, Ts, limits, rects, placed, points, None, **kw).half
                except PlanningError:
                    raise_if_interrupted()
                    if "cold" in applying:
                        continue  # the outline's solve from the search's guess is a start of its own
            found.append(free_half(name, a, b, Ts, limits, rects, placed, cfg, guess, **kw).half)
        except PlanningError as e:
            raise_if_interrupted()  # the next start is tried, an interrupt is not
            errors.append(e)
    if not found:
        raise errors[0]
    return _Found(min(found, key=lambda half: half.N), len(applying))


def free_half(name, a, b, Ts, limits, rects, placed, cfg, warm, *, regain, t_min=0.0, forward_only=False):
    """The free-time half under the first of ``limits`` that plans it, ``t_min`` (s) long at least; the
    last one's error. A half that plans only without ``t_min`` is kept: the machine then waits for the
    boom at the truck, and the wait is booked (the resampling at Ts can fail on a half stretched to
    h = 0.35-0.5 s, measured on the reduced test site: the time is spread unevenly over the gears)."""
    kw = dict(
        regain=regain, outline_safety_distance=placed.outline_safety_distance, warm=warm, forward_only=forward_only
    )
    N, D = placed.planner.N, placed.safety_distance
    tries = [(p, t) for t in ((t_min, 0.0) if t_min > 0.0 else (0.0,)) for p in limits]
    for p, t in tries[:-1]:
        try:
            return _Found(plan_half(name, a, b, N, Ts, p, rects, D, cfg, min_duration_s=t, **kw))
        except PlanningError:
            raise_if_interrupted()  # the next limits (or no minimum) are tried next, an interrupt is not
    p, t = tries[-1]
    return _Found(plan_half(name, a, b, N, Ts, p, rects, D, cfg, min_duration_s=t, **kw))


_N_MIN = 10
"""The shortest half the search tries without a minimum duration (knots): plan_half_shortest's default."""


def shortest_half(name, a, b, Ts, limits, rects, D, cfg, n_max, n_start, *, regain, outline, n_min=_N_MIN):
    """The shortest half under the first of ``limits`` (vehicle parameters) that plans it; the last one's error."""
    # Half 0 starts where the machine stopped, which may be a few centimetres inside D (regain).
    kw = dict(n_max=n_max, n_start=n_start, regain=regain, outline_safety_distance=outline, n_min=n_min)
    for p in limits[:-1]:
        try:
            return plan_half_shortest(name, a, b, Ts, p, rects, D, cfg, **kw)
        except PlanningError:
            raise_if_interrupted()  # the machine's own limits are tried next, an interrupt is not
    return plan_half_shortest(name, a, b, Ts, limits[-1], rects, D, cfg, **kw)


def _plans_from_nominal(placed, half: int, n_max: int, cfg: PlannerOptions) -> bool:
    """Whether half ``half`` of the placed site plans from the nominal poses at the longest N."""
    a, b = ((placed.loading_pose, placed.unloading_pose), (placed.unloading_pose, placed.loading_pose))[half]
    try:
        plan_half(
            HALF_NAMES[half],
            a,
            b,
            n_max,
            placed.planner.Ts,
            placed.vehicle,
            placed.rectangles(),
            placed.safety_distance,
            cfg,
            outline_safety_distance=placed.outline_safety_distance,
        )
        return True
    except PlanningError:
        raise_if_interrupted()
        return False
