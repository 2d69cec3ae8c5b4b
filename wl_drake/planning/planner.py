r"""Offline NL-MPC planner of the Y-shaped loading cycle (paper Sec. 2.2, eq. 4, Table 1): solving each
half's program and assembling a :class:`~wl_drake.planning.plan.Plan`.

The program of a half, NLP (4), is :func:`~wl_drake.planning.half_program.build_half_program`; here it
is solved with IPOPT (SNOPT selectable) from the initial guess, verified, and the two halves make a plan.
The plan is re-verified on its own (:func:`wl_drake.planning.verify_half`), so a loose ``tol`` costs
nothing in the plan's accuracy.

The turning point is not fixed: the initial guess (:mod:`wl_drake.planning.initial_guess`)
reverses first and then drives forward, and the optimiser moves the cusp.

A half the solver does not find, or that fails a check, raises :class:`~wl_drake.errors.PlanningError`
with what to change (the time N Ts or the geometry).
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from types import SimpleNamespace

import numpy as np
from pydrake.solvers import SolutionResult

from wl_drake.errors import PlanningError, raise_if_interrupted
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import status_text
from wl_drake.planning.failure_hint import failure_hint, option_hints
from wl_drake.planning.free_retry import (
    ResampledShort,
    ResampleFailed,
    clearance_shortfall,
    matched_knots,
    retry_margin,
)
from wl_drake.planning.free_time import RESAMPLE_KEEP_MARGIN, cold_guess, outline_keep, resample, warm_guess
from wl_drake.planning.half_program import PlannerOptions, build_half_program, gears_of
from wl_drake.planning.half_solve import WARM_IPOPT, add_iterations, pairs_kept, solve_from, solve_pruned
from wl_drake.planning.initial_guess import initial_guess
from wl_drake.planning.outline_check import kept_clearance
from wl_drake.planning.plan import (
    Plan,
    PlanHalf,
    driving_direction,
    min_frame_clearance,
    point_clearances,
    regain_floor,
    verify_half,
)
from wl_drake.planning.search import search_guess
from wl_drake.site.scenario import DEFAULT_OUTLINE_SAFETY_DISTANCE

HALF_NAMES = ("pile_to_truck", "truck_to_pile")


def plan_half(
    name: str,
    start,
    goal,
    N: int,
    Ts: float,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg: PlannerOptions | None = None,
    *,
    regain: bool = False,
    outline_safety_distance: float = DEFAULT_OUTLINE_SAFETY_DISTANCE,
    warm=None,
    min_duration_s: float = 0.0,
    forward_only: bool = False,
) -> PlanHalf:
    """Plan one half; raises :class:`PlanningError` when the solver fails.

    ``safety_distance``: the points' distance (m, ``collision_model='points'``);
    ``outline_safety_distance``: the outline's (m, ``'outline'``). With ``cfg.timing == 'free'`` N is
    ignored (``cfg.free_knots`` knots of a free interval) and the half returned has knots of Ts, as many
    as it needs (:mod:`wl_drake.planning.free_time`).
    ``regain``: a start inside the safety distance (a machine that stopped a few centimetres inside it)
    is planned from, regaining the distance over the first knots (:func:`~wl_drake.planning.plan.regain_floor`);
    False: the start must keep it, as the site's poses do.
    ``warm``: a previous half to start from (anything with ``t``, ``x``, ``u``: the last cycle's, moved
    with the truck; :func:`~wl_drake.planning.free_time.warm_guess`); None: the cold first guess (a
    free-time half's: the search, ``cfg.first_guess``; a fixed half's: the reverse-then-forward curve).

    A free-time half is tried again where a second try is cheap and can succeed (:mod:`~wl_drake.planning.free_retry`):
    solved again with a larger margin, from its own solution, when the resampling at Ts took the outline
    (or the axle points) inside the distance (short at the last margin: from the next start); on knots
    nearer Ts, from its own solution, when the resampling missed the goal on coarser or much finer ones;
    from the cold first guess when a warm start fails, and from a second search's path
    (:attr:`PlannerOptions.second_search`) when that fails too. ``solve_time_s`` and ``iterations``: the tries' sums.

    ``min_duration_s``: the shortest a free-time half may last (s), the boom's lift time for the
    pile -> truck half of a shift (issue 29); a fixed half lasts N Ts, so it is its caller's N.
    ``forward_only``: a free-time half that drives forward without a cusp (a return to the pile from
    where a stop left the machine facing it: its guess the search's with ``start_direction`` +1);
    False: reverse first, one cusp, as the loading cycle's halves.
    """
    cfg = cfg or PlannerOptions()
    if not (isinstance(min_duration_s, (int, float)) and 0.0 <= min_duration_s < math.inf):
        raise ValueError(f"min_duration_s: must be a finite duration >= 0 s, got {min_duration_s!r}")
    if cfg.timing == "free" and min_duration_s > cfg.free_knots * cfg.knot_interval_bounds[1]:
        raise ValueError(
            f"min_duration_s: {min_duration_s:g} s is beyond the longest free-time half, free_knots * h_max = "
            f"{cfg.free_knots * cfg.knot_interval_bounds[1]:g} s"
        )
    args = (name, start, goal, N, Ts, p, obstacles, safety_distance)
    kw = dict(regain=regain, outline_safety_distance=outline_safety_distance, min_duration_s=float(min_duration_s))
    if forward_only:
        if cfg.timing != "free" or cfg.first_guess == "local":
            raise ValueError("forward_only: a free-time half with the search's first guess only")
        # The local guess reverses first: where the search finds no forward path, there is none to try.
        cfg = replace(cfg, search=replace(cfg.search, start_direction=1), second_search=None, first_guess="search_only")
        kw["forward_only"] = True
    if cfg.timing != "free":
        return _plan_half_once(*args, cfg, warm=warm, **kw)
    spent, its = 0.0, 0
    tries = [(cfg, warm)] + ([(cfg, None)] if warm is not None else [])
    if cfg.first_guess != "local" and cfg.second_search is not None:
        tries.append((replace(cfg, search=cfg.second_search, second_search=None), None))
    while tries:
        c, w = tries.pop(0)
        try:
            half = _plan_half_once(*args, c, warm=w, **kw)
            return replace(
                half, solve_time_s=spent + half.solve_time_s, iterations=add_iterations(its, half.iterations)
            )
        except ResampledShort as e:
            spent, its = spent + e.half.solve_time_s, add_iterations(its, e.half.iterations)
            margin = retry_margin(c.resample_margin, e.shortfall)
            if margin is not None:
                tries.insert(0, (replace(c, resample_margin=margin), e.half))
            elif not tries:  # short at the last margin: the next try (a cold start, the second search)
                raise
        except ResampleFailed as e:
            spent, its = spent + e.solve_time_s, add_iterations(its, e.iterations)
            finer = matched_knots(e.knots, c, Ts)
            if finer is not None:
                t, x, u = e.knots
                tries.insert(0, (finer, SimpleNamespace(t=t, x=x, u=u)))
            elif not tries:  # else the next try (a cold start, the second search), as any failed try
                raise
        except PlanningError:
            raise_if_interrupted()
            if not tries:
                raise
    raise AssertionError("unreachable: the last try returns or raises")


def _plan_half_once(
    name: str,
    start,
    goal,
    N: int,
    Ts: float,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg: PlannerOptions,
    *,
    regain: bool = False,
    outline_safety_distance: float = DEFAULT_OUTLINE_SAFETY_DISTANCE,
    warm=None,
    min_duration_s: float = 0.0,
    forward_only: bool = False,
) -> PlanHalf:
    """One try of :func:`plan_half` (its arguments), raising :class:`ResampledShort` for a solved free-time
    half that its resampling took inside the distance."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    outline = cfg.collision_model == "outline"
    D = float(outline_safety_distance if outline else safety_distance)
    # The program and its guess see the planning limit; the plan is verified against the machine's.
    p_plan = replace(p, gamma_max=p.gamma_max - cfg.articulation_margin) if cfg.articulation_margin else p
    if cfg.speed_margin:
        p_plan = replace(p_plan, v_max=(1.0 - cfg.speed_margin) * p.v_max, a_max=(1.0 - cfg.speed_margin) * p.a_max)
    c0 = _start_clearance(start, p, obstacles, outline) if (regain and obstacles) else math.inf
    if c0 <= 0.0:
        raise PlanningError(f"planning {name}: the start has {_PART[outline]} inside an obstacle ({c0:.3f} m)")
    free = cfg.timing == "free"
    n = cfg.free_knots if free else N
    D_prog = D + cfg.resample_margin if free else D
    start_clearance = c0 if c0 < D_prog else None
    floor = regain_floor(c0, D_prog, n) if start_clearance is not None else None
    # The guess scores the axle points: for the outline, the frames' half width beyond them.
    d_guess = D + 0.5 * p.width if outline else D
    if warm is not None:
        x0, u0, h0 = warm_guess(warm, start, goal, n)
        guess_info = {"path_length_m": float(np.sum(np.hypot(*np.diff(x0[:, :2], axis=0).T)))}
    elif free and cfg.first_guess != "local":
        # From a start inside the distance (regain), the search keeps what the start keeps: its path
        # regains no distance, the program's floor does (a safe stop leaves the machine inside it).
        D_search = min(float(outline_safety_distance), c0 - 1e-3) if outline else float(outline_safety_distance)
        x0, u0, h0, guess_info = _search_or_local(
            name, start, goal, n, p_plan, obstacles, d_guess, cfg, D_search, local=cfg.first_guess == "search"
        )
    elif free:
        x0, u0, h0, guess_info = cold_guess(start, goal, n, p_plan, obstacles, d_guess, cfg.guess)
    else:
        x0, u0, guess_info = initial_guess(start, goal, N, Ts, p_plan, obstacles, d_guess, cfg.guess)
        h0 = Ts
    if not free:  # a warm half of another duration, stretched onto N Ts
        u0, h0 = u0 * (h0 / Ts), Ts
    # Rows far from the guess are left out of free-time halves (the fixed halves keep every row, so the
    # paper-timed plans are the ones docs/ measured).
    near = x0 if free else None
    # A free-time half drives in the guess's gears: reverse to its cusp's knot, forward after (the
    # search decided where the cusp goes; a second cusp is refused by the verifier anyway).
    gears = gears_of(u0[:, 0]) if free and cfg.fix_gears else None
    if forward_only and cfg.fix_gears:
        gears = np.ones(n + 1)
    timed = dict(min_duration_s=min_duration_s) if free else {}
    rows = replace(cfg, outline_pair_radius=cfg.warm_pair_radius) if warm is not None else cfg
    problem = build_half_program(
        start, goal, n, Ts, p_plan, obstacles, D_prog, rows, clearance_floor=floor, near=near, gears=gears, **timed
    )
    extra = WARM_IPOPT if warm is not None else {}
    if problem.pruned:

        def every(near=None):  # every row, or those near the paths ``near`` (m, n+1, 4) by the guess's radius
            wide = rows if near is not None else replace(cfg, outline_pair_radius=math.inf)
            kept = dict(clearance_floor=floor, near=near, gears=gears, **timed)
            return build_half_program(start, goal, n, Ts, p_plan, obstacles, D_prog, wide, **kept)

        def keeps(result, problem):  # no interior knot nearer than the distance to a left-out pair
            lower = D_prog if floor is None else np.asarray(floor)[1:-1, None, None]
            return pairs_kept(result.GetSolution(problem.X), p_plan, obstacles, lower)

        result, problem, solve_time, iterations = solve_pruned(problem, (x0, u0, h0), cfg, extra, every, keeps)
    else:
        result, solve_time, iterations = solve_from(problem, x0, u0, h0, cfg, extra)

    x, u = result.GetSolution(problem.X), result.GetSolution(problem.U)
    knots, sampled = None, None
    if free and result.is_success():
        h = result.GetSolution(problem.H)
        knots = (problem.step_times(h), x, u)
        # The steps keep the frames out of D at the knots (a plan from a start inside D has its ramp: none).
        keep = outline_keep(p_plan, obstacles, D + RESAMPLE_KEEP_MARGIN) if outline and floor is None else None
        # A knot more as the last resort where no re-solve on other knots would follow (free_retry).
        sampled = resample(x, u, knots[0], Ts, p_plan, goal, keep=keep, spare=matched_knots(knots, cfg, Ts) is None)
        if sampled is None:
            raise ResampleFailed(
                f"planning {name}: the free-time solution ({n} knots of {'/'.join(f'{v:.4f}' for v in h)} s) "
                f"could not be resampled at Ts = {Ts:g} s within the limits",
                knots,
                solve_time,
                iterations,
            )
        x, u = sampled

    def verified(x, u):
        half = PlanHalf(
            name=name,
            t=np.arange(len(x)) * Ts,
            x=x,
            u=u,
            direction=driving_direction(u[:, 0]),
            solver=result.get_solver_id().name(),
            status=status_text(result),
            solve_time_s=solve_time,
            iterations=iterations,
            cost=float(result.get_optimal_cost()) if np.isfinite(result.get_optimal_cost()) else float("nan"),
            min_clearance_m=float(point_clearances(x, p, obstacles).min()) if obstacles else float("inf"),
            min_frame_clearance_m=min_frame_clearance(x, p, obstacles),
            program_knots=knots,
        )
        check = verify_half(
            half,
            start,
            goal,
            p,
            obstacles,
            safety_distance,
            start_clearance=start_clearance,
            collision_model=cfg.collision_model,
            outline_safety_distance=outline_safety_distance,
            forward_only=forward_only,
        )
        return half, check

    half, check = verified(x, u)
    problems = check.violations()
    rounded = sampled is not None and len(x) - 1 < math.ceil(knots[0][-1] / Ts - 1e-9)
    if rounded and problems and check.outline is not None and set(problems) <= set(check.outline.problems):
        # Rounded down onto one knot fewer, the faster half may pass nearer: the knots it was solved for.
        again = resample(*knots[1:], knots[0], Ts, p_plan, goal, round_down=False, keep=keep)
        if again is not None:
            half, check = verified(*again)
    problems = check.violations()
    acceptable = result.is_success()  # Drake's SolutionResult: IPOPT's acceptable point counts as found
    if not (acceptable and not problems):
        worst = problems[0] if problems else "none of the checked constraints (the solver still failed)"
        # A solver failure gets a hint at what to change; a solved plan that fails a check
        # (a second cusp, say) is described by that check alone.
        if acceptable:
            hint = ""
        elif result.get_solution_result() == SolutionResult.kIterationLimit:
            hint = (
                f"; the solver stopped at its iteration limit ({cfg.max_iterations}): raise it "
                f"(`wl-drake plan --max-iterations`, default {PlannerOptions().max_iterations})"
            )
        elif free:
            hint = ""
        else:
            hint = failure_hint(start, goal, guess_info["path_length_m"], N * Ts, p)
        if cfg.articulation_margin > 0:
            hint += (
                f"; the articulation margin ({cfg.articulation_margin:g} rad) widens every turn, so a smaller "
                f"one may plan this site"
            )
        hint += option_hints(free, outline, float(outline_safety_distance))
        ran = f"solver {half.solver} status '{half.status}' after {iterations if iterations is not None else '?'} iterations"
        message = (
            f"planning {name} failed: {ran}, but the half it found fails a check: {worst}{hint}"
            if acceptable
            else f"planning {name} failed: {ran}; most violated: {worst}{hint}"
        )
        shortfall = clearance_shortfall(check, problems, outline_safety_distance) if free and acceptable else None
        if shortfall is not None:
            raise ResampledShort(message, half, shortfall)
        raise PlanningError(message)
    return half


_PART = {True: "a frame", False: "an axle point"}


def _search_or_local(
    name, start, goal, n: int, p: VehicleParams, obstacles, d_guess: float, cfg, D: float, local: bool = True
):
    """A free-time half's cold guess: the search's path (:func:`~wl_drake.planning.search.search_guess`, the
    outline at D (m)) on n knots of its own profile's interval; where the search finds none at its
    resolution, the local reverse-then-forward guess (``d_guess`` its axle points' distance), unless not
    ``local`` (a forward-only half: the search's error is the half's)."""
    try:
        path = search_guess(start, goal, p, obstacles, outline_safety_distance=D, settings=cfg.search, name=name)
    except PlanningError:
        if not local:
            raise
        return cold_guess(start, goal, n, p, obstacles, d_guess, cfg.guess)
    x0, u0, h0 = path.resample(n)
    return x0, u0, h0, {"path_length_m": path.length}


def _start_clearance(start, p: VehicleParams, obstacles: list[Rectangle], outline: bool) -> float:
    """The start's clearance (m) by the collision model: its kept-out parts' or its axle points'."""
    if outline:
        return float(kept_clearance(start[None], p, obstacles)[0])
    return float(point_clearances(start[None], p, obstacles).min())


def plan_cycle(scenario, cfg: PlannerOptions | None = None, *, progress=None, warm: Plan | None = None) -> Plan:
    """Plan both halves of the loading cycle of ``scenario``.

    ``progress``: optional callable taking a one-line status string. ``warm``: a plan whose halves each
    half starts from (:func:`plan_half`'s ``warm``).
    """
    cfg = cfg or PlannerOptions()
    p = scenario.vehicle
    cfg.validate_for(scenario)
    rects = scenario.rectangles()
    N, Ts = scenario.planner.N, scenario.planner.Ts
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    halves = []
    timing = f"N = {N}, Ts = {Ts:g} s" if cfg.timing == "fixed" else f"free time on {cfg.free_knots} knots, then Ts"
    for name, (a, b) in zip(HALF_NAMES, ends):
        if progress:
            progress(f"planning {name} ({timing}, {cfg.collision_model}) with {cfg.solver_name().upper()} ...")
        half = plan_half(
            name,
            a,
            b,
            N,
            Ts,
            p,
            rects,
            scenario.safety_distance,
            cfg,
            outline_safety_distance=scenario.outline_safety_distance,
            warm=warm.halves[len(halves)] if warm is not None else None,
        )
        if progress:
            progress(
                f"  {half.status}: {half.iterations} iterations, {half.solve_time_s:.2f} s, cost {half.cost:.2f}, "
                f"min clearance {half.min_clearance_m:.3f} m"
            )
        halves.append(half)
    return Plan(
        scenario=scenario.name,
        scenario_sha256=scenario.sha256(),
        Ts=Ts,
        N=N,
        vehicle=asdict(p),
        halves=halves,
        articulation_margin=float(cfg.articulation_margin),
        collision_model=cfg.collision_model,
        timing=cfg.timing,
    )
