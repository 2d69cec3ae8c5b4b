r"""A shift's cycle planned ahead (issue 26): the request, its planning with a retry, and its latency.

A :class:`CycleRequest` holds everything a cycle's plan depends on (the truck, the pose it is planned
from, the knot hint, the warm start), so that the plan is a function of the request alone and the same in this
process and in a worker (:mod:`wl_drake.sim.shift.worker`): a shift repeats whether it plans ahead in
a worker or not.

:func:`plan_requested_cycle` plans it (:func:`~wl_drake.planning.shift_cycle.plan_shift_cycle`); a
cycle that does not plan and is not confirmed unreachable is **retried** before it is skipped (a
free-time half has fallen back to the search's guess already when its starts failed, the last cycle's
path may lead the guess to the wrong side: ``ShiftSettings.free_starts``): both
halves once at the longest knot count ``n_max`` with the confirming iteration limit, from the
request's own poses (a search gives up at 300 iterations, and a longer half has more room). A
skipped cycle's reason then says what each try found.

When the plan is available in simulated time is a stated parameter, never the wall clock
(:func:`cycle_latency_s`)::

    L_k = sum over the tries j of max(0, L + s (2 u_kj - 1)),   u_kj ~ U[0, 1) from [seed, 26, k]

with ``L`` = ``ShiftSettings.plan_latency_s`` and ``s`` its spread. A request made at t_r is
available at t_r + L_k; a cycle due at t_d (the last one's end) starts at max(t_d, t_r + L_k), and
the machine waits the difference.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from wl_drake.errors import PlanningError, raise_if_interrupted
from wl_drake.planning.half_program import PlannerOptions
from wl_drake.planning.plan import Plan
from wl_drake.planning.planner import HALF_NAMES, plan_half
from wl_drake.planning.shift_cycle import CyclePlan, plan_shift_cycle, start_pose
from wl_drake.planning.shift_settings import ShiftSettings
from wl_drake.site.truck import TruckPose

LATENCY_STREAM = 26
"""The second word of the latency's seeded stream ``[seed, 26, cycle]`` (issue 26)."""


@dataclass(frozen=True)
class CycleRequest:
    """What cycle ``k``'s plan is made from."""

    k: int
    truck: TruckPose
    start: tuple
    """The pose [x, y, theta, gamma] the cycle is planned from: measured, or where the last plan ends."""
    t_request: float
    """Simulated time of the request (s): the plan is available ``cycle_latency_s`` later."""
    n_start: tuple | None
    """The last planned cycle's knot counts, where the shortest-half search starts."""
    measured: bool
    """Whether :attr:`start` is the measured pose (False: predicted, the last plan's end)."""
    warm: Plan | None = None
    """The last planned cycle's plan, the free-time planner's warm start (its path moved with the truck);
    None: a cold start."""
    min_duration_s: tuple = (0.0, 0.0)
    """The shortest each half may be (s): half 0's is the boom's lift time (issue 29)."""


@dataclass
class RequestedPlan:
    """A request's plan (its :class:`CyclePlan`, on a timeline at 0) and how many tries it took."""

    request: CycleRequest
    planning: CyclePlan
    tries: int
    """Plans tried, each taking the stated latency: a free-time cycle's starts (``ShiftSettings.free_starts``
    and the fallback to the search's guess; 1 for the search), then 1 for the retry at the longest halves."""


def cycle_latency_s(settings: ShiftSettings, seed: int, k: int, tries: int) -> float:
    """``L_k`` of the module docstring (s)."""
    u = np.random.default_rng([int(seed), LATENCY_STREAM, int(k)]).random(tries)
    spread = settings.plan_latency_spread_s * (2.0 * u - 1.0)
    return float(np.sum(np.maximum(0.0, settings.plan_latency_s + spread)))


def plan_requested_cycle(
    scenario, request: CycleRequest, *, cfg: PlannerOptions, settings: ShiftSettings
) -> RequestedPlan:
    """Plan ``request`` (module docstring): its timeline starts at 0, :func:`retimed` moves it."""
    start = np.asarray(request.start, float)
    kw = dict(cfg=cfg, settings=settings, n_start=request.n_start, min_duration_s=request.min_duration_s)
    warm = {"warm": request.warm} if request.warm is not None else {}
    cp = plan_shift_cycle(scenario, request.truck, start, 0.0, **kw, **warm)
    # A free-time cycle's confirmation is a free-time solve too: only the longest fixed halves confirm it.
    free = getattr(cfg, "timing", "fixed") == "free"
    # attempts 0: refused before any solve (the truck beyond the machine's reach), nothing to retry.
    if cp.plan is not None or (cp.confirmed_unreachable and not free) or cp.scenario is None or not cp.attempts:
        return RequestedPlan(request, cp, cp.starts)
    # Each half fell back to the search's guess already (best_free_half): the longest fixed halves, once.
    tries = cp.starts + 1
    wall0 = time.perf_counter()
    try:
        plan = _longest_cycle(cp.scenario, start, cfg, settings)
    except PlanningError as e:
        raise_if_interrupted()
        cp = replace(
            cp,
            reason=f"{cp.reason}; retried at the longest halves with {settings.confirm_iterations} iterations: {e}",
            wall_time_s=cp.wall_time_s + time.perf_counter() - wall0,
            attempts=cp.attempts + 1,
            retried=True,
            # From the nominal poses (a cycle planned ahead starts at the loading pose), the longest fixed
            # halves failing too confirms it; from a measured start, the search's confirmation stands.
            confirmed_unreachable=cp.confirmed_unreachable or not request.measured,
        )
        return RequestedPlan(request, cp, tries)
    retried = CyclePlan(
        plan,
        cp.scenario,
        "",
        False,
        cp.wall_time_s + time.perf_counter() - wall0,
        cp.attempts + 2,
        tuple(h.N for h in plan.halves),
        retried=True,
    )
    return RequestedPlan(request, retried, tries)


def _longest_cycle(placed, start, cfg: PlannerOptions, settings: ShiftSettings) -> Plan:
    """Both halves at ``n_max`` knots with the confirming iteration limit, under the speed margin's limits
    and then the machine's (as the search); raises the last :class:`PlanningError`."""
    p, Ts = placed.vehicle, placed.planner.Ts
    n_max = int(round(settings.n_max_factor * placed.planner.N))
    # Fixed knots here: the free-time planner has no longer half to try, the longest fixed one has room.
    patient = replace(cfg, max_iterations=settings.confirm_iterations, timing="fixed")
    m = settings.speed_margin
    limits = [replace(p, v_max=(1.0 - m) * p.v_max, a_max=(1.0 - m) * p.a_max), p] if m > 0.0 else [p]
    ends = [
        (start_pose(start, placed, cfg), np.asarray(placed.unloading_pose, float)),
        (np.asarray(placed.unloading_pose, float), np.asarray(placed.loading_pose, float)),
    ]
    halves = []
    for h, (a, b) in enumerate(ends):
        for i, q in enumerate(limits):
            try:
                halves.append(
                    plan_half(
                        HALF_NAMES[h],
                        a,
                        b,
                        n_max,
                        Ts,
                        q,
                        placed.rectangles(),
                        placed.safety_distance,
                        patient,
                        regain=h == 0,
                        outline_safety_distance=placed.outline_safety_distance,
                    )
                )
                break
            except PlanningError:
                raise_if_interrupted()
                if i == len(limits) - 1:
                    raise
    fields = {"scenario": placed.name, "scenario_sha256": placed.sha256(), "Ts": Ts, "N": placed.planner.N}
    fields.update(vehicle=asdict(p), halves=halves, articulation_margin=float(cfg.articulation_margin))
    # 'free': the halves are not the site's N knots (as the shift's search halves, plan_shift_cycle).
    return Plan(**fields, t0=0.0, collision_model=cfg.collision_model, timing="free")


def retimed(planning: CyclePlan, t0: float, wait_s: float, latency_s: float) -> CyclePlan:
    """``planning`` with its plan's timeline at ``t0`` (when the cycle starts, after the wait) and the wait
    and latency booked."""
    plan = replace(planning.plan, t0=float(t0)) if planning.plan is not None else None
    return replace(planning, plan=plan, wait_s=float(wait_s), latency_s=float(latency_s))
