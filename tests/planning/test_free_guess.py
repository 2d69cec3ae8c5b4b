"""The free-time half's first guess, gears, pruned rows, solver and retries (issue 26), on reduced problems."""

from dataclasses import replace

import numpy as np
import pytest

import wl_drake.planning.free_retry as free_retry
import wl_drake.planning.half_solve as half_solve
import wl_drake.planning.planner as planner
from wl_drake.errors import PlanningError
from wl_drake.model import assess_outline
from wl_drake.planning import PlannerOptions, build_half_program
from wl_drake.planning.half_program import gears_of
from wl_drake.planning.search import search_guess

pytestmark = pytest.mark.loop


@pytest.fixture(scope="module")
def site(truck_only_site):
    return truck_only_site


CFG = PlannerOptions(timing="free", free_knots=30)


@pytest.fixture(scope="module")
def plan(pile_to_truck):
    """``plan(site, cfg=CFG, **kw)``: the site's pile -> truck half (conftest's ``pile_to_truck``)."""
    return lambda site, cfg=CFG, **kw: pile_to_truck(site, cfg, **kw)


@pytest.fixture(scope="module")
def cold(site, plan):
    return plan(site)


def test_gears_follow_the_one_cusp_of_a_guess():
    v = np.array([0.0, -0.5, -1.0, -0.2, 0.0, 0.3, 1.0, 0.0])
    np.testing.assert_array_equal(gears_of(v), [-1, -1, -1, -1, -1, 1, 1, 1])
    assert gears_of(np.array([0.0, 1.0, 1.0, 0.0])) is None  # no cusp: the sign stays free
    assert gears_of(np.array([0.0, -1.0, 1.0, -1.0, 0.0])) is None  # two cusps


def test_fixed_gears_give_the_reverse_and_the_forward_part_an_interval_each(site):
    gears = np.array([-1] * 12 + [1] * 19)
    start, goal = np.asarray(site.loading_pose), np.asarray(site.unloading_pose)
    args = (start, goal, 30, 0.2, site.vehicle, site.rectangles(), 0.5, CFG)
    problem = build_half_program(*args, gears=gears)
    assert len(problem.H) == 2 and problem.segment.tolist() == [0] * 12 + [1] * 18
    np.testing.assert_allclose(problem.step_times([0.1, 0.3])[[0, 12, 30]], [0.0, 1.2, 6.6])
    assert len(build_half_program(*args).H) == 1


def test_a_free_half_starts_from_the_search_and_solves_with_snopt(site, cold, outline_check):
    assert cold.solver == "SNOPT" and CFG.solver_name() == "snopt"
    assert isinstance(cold.iterations, int) and cold.iterations > 0  # read from SNOPT's print file
    assert outline_check(site, cold).violations() == []
    # Not slower than the search's own profile, which is feasible at the machine's limits.
    path = search_guess(site.loading_pose, site.unloading_pose, site.vehicle, site.rectangles())
    assert cold.N * site.planner.Ts <= path.duration


def test_the_search_guess_is_collision_free_by_the_outline(site):
    path = search_guess(site.loading_pose, site.unloading_pose, site.vehicle, site.rectangles())
    x, _, _ = path.resample(200)
    assert assess_outline(x, site.vehicle, site.rectangles()).min_frame_clearance >= site.outline_safety_distance


def test_rows_far_from_the_guess_are_left_out_and_the_plan_is_the_same(site, cold, plan, outline_check):
    far = PlannerOptions(timing="free", free_knots=30, outline_pair_radius=0.6)
    every = replace(far, outline_pair_radius=np.inf)
    start, goal = np.asarray(site.loading_pose), np.asarray(site.unloading_pose)
    near = np.linspace(start, goal, 31)
    args = (start, goal, 30, 0.2, site.vehicle, site.rectangles(), 0.5)
    few = build_half_program(*args, far, near=near)
    full = build_half_program(*args, every, near=near)
    assert few.pruned and not full.pruned
    rows = [sum(b.evaluator().num_outputs() for b in P.prog.generic_constraints()) for P in (few, full)]
    assert rows[0] < rows[1]
    tight = plan(site, far)  # at a radius near the solution
    assert outline_check(site, tight).violations() == []
    assert abs(tight.N - cold.N) <= 1


def test_rows_near_either_of_two_paths_are_those_near_one_or_the_other(site, monkeypatch):
    """The program a pruned solution that met a left-out pair is solved again in keeps the rows near the
    guess or near that solution (half_solve.solve_pruned): built near both paths, its rows (knot, pair,
    corner) are those near one path or the other."""
    import wl_drake.planning.half_clearance as half_clearance
    from wl_drake.optim import OutlineChunk, constrained_pairs

    made = []
    monkeypatch.setattr(
        half_clearance, "OutlineChunk", lambda *a, **kw: made.append(OutlineChunk(*a, **kw)) or made[-1]
    )
    cfg = PlannerOptions(timing="free", free_knots=30, outline_pair_radius=1.0)
    start, goal = np.asarray(site.loading_pose), np.asarray(site.unloading_pose)
    a = np.linspace(start, goal, 31)
    b = a + np.array([0.0, 2.0, 0.0, 0.0]) * np.sin(np.linspace(0.0, np.pi, 31))[:, None]
    rects = site.rectangles()

    def kept(near):  # {(knot, pair, corner)} of the outline rows the program keeps
        problem = build_half_program(start, goal, 30, 0.2, site.vehicle, rects, 0.5, cfg, near=near)
        (b_,) = [c for c in problem.prog.generic_constraints() if "clearance" in c.evaluator().get_description()]
        index = {problem.X[i, 0].get_id(): i for i in range(len(problem.X))}
        knots = [index[v.get_id()] for v in b_.variables()[::4]]
        pairs = [constrained_pairs(rects).index(pair) for pair in made[-1].pairs]
        return {(knots[i], pairs[j], c) for i, j, c in zip(*np.nonzero(made[-1].keep))}

    near_a, near_b, near_both = kept(a), kept(b), kept(np.stack([a, b]))
    assert near_a != near_b
    assert near_both == near_a | near_b


def _pruned_solves(site, plan, monkeypatch, failed_checks: int):
    """Plan the site's half at a 0.6 m radius with the first ``failed_checks`` checks against the left-out
    pairs forced to fail: (the half, each solve's (pruned, rows, start states, iterations))."""
    calls, real_solve, real_pruned = [], half_solve.solve_from, planner.solve_pruned

    def spy(problem, x0, u0, h0, cfg, extra):
        out = real_solve(problem, x0, u0, h0, cfg, extra)
        rows = sum(b.evaluator().num_outputs() for b in problem.prog.generic_constraints())
        calls.append((problem.pruned, rows, np.array(x0), out[2]))
        return out

    def pruned(problem, guess, cfg, extra, every, keeps):
        checks = []

        def keeps_after_the_forced(result, problem):
            checks.append(problem)
            return len(checks) > failed_checks and keeps(result, problem)

        return real_pruned(problem, guess, cfg, extra, every, keeps_after_the_forced)

    monkeypatch.setattr(half_solve, "solve_from", spy)
    monkeypatch.setattr(planner, "solve_pruned", pruned)
    return plan(site, replace(CFG, outline_pair_radius=0.6)), calls


def test_a_pruned_solution_that_meets_a_left_out_pair_is_solved_again_with_the_rows_near_it(
    site, plan, monkeypatch, outline_check
):
    """A pruned solution that comes nearer than D to a left-out pair (forced: the first check says so) is
    solved again, from itself, in a program that keeps the rows near the guess and near the solution, at
    least the first program's and still not every row; the half verifies."""
    half, calls = _pruned_solves(site, plan, monkeypatch, 1)
    assert len(calls) == 2 and calls[0][0] and calls[1][0]  # two solves, both of programs that leave rows out
    assert calls[1][1] >= calls[0][1]  # the second keeps the rows near the first's solution too
    assert not np.array_equal(calls[1][2], calls[0][2])  # from the first solution, not the guess
    assert outline_check(site, half).violations() == []


def test_a_pruned_solution_that_keeps_meeting_left_out_pairs_ends_with_every_row(
    site, plan, monkeypatch, outline_check
):
    """Forced to fail the check three times: the pruned program from the guess, the program near the guess
    and the solution from that solution and then from the guess, and at last every row from the last
    solution; the half's iterations are the solves' sum, and it verifies."""
    half, calls = _pruned_solves(site, plan, monkeypatch, 3)
    assert [c[0] for c in calls] == [True, True, True, False]  # pruned, near both (twice), every row
    guess = calls[0][2]
    assert not np.array_equal(calls[1][2], guess) and np.array_equal(calls[2][2], guess)
    assert calls[1][1] == calls[2][1] < calls[3][1]  # the same program twice, then every row
    assert not np.array_equal(calls[3][2], guess)  # every row from the last solution
    assert half.iterations == sum(c[3] for c in calls)
    assert outline_check(site, half).violations() == []


def test_rows_are_left_out_knot_by_knot_and_keep_their_knots_floors(site, monkeypatch):
    """A row (knot, pair, corner) is kept where the guess brings it within the radius at its knot or a
    neighbour, and its lower bound is its own knot's floor (the regain ramp), not its chunk's first."""
    import wl_drake.planning.half_clearance as half_clearance
    from wl_drake.optim import OutlineChunk, constrained_pairs, outline_rows

    made = []

    def recorded(*args, **kw):
        made.append(OutlineChunk(*args, **kw))
        return made[-1]

    monkeypatch.setattr(half_clearance, "OutlineChunk", recorded)
    cfg = PlannerOptions(timing="free", free_knots=30, outline_pair_radius=1.5)
    start, goal = np.asarray(site.loading_pose), np.asarray(site.unloading_pose)
    near = np.linspace(start, goal, 31)
    floor = np.linspace(0.3, 0.5, 31)
    rects = site.rectangles()
    problem = build_half_program(start, goal, 30, 0.2, site.vehicle, rects, 0.5, cfg, near=near, clearance_floor=floor)
    rows, _ = outline_rows(near, site.vehicle, rects, constrained_pairs(rects), gradient=False)
    reach = rows.copy()
    reach[1:] = np.minimum(reach[1:], rows[:-1])
    reach[:-1] = np.minimum(reach[:-1], rows[1:])
    bindings = [b for b in problem.prog.generic_constraints() if b.evaluator().get_description().startswith("clear")]
    assert len(bindings) == len(made) == 1  # one binding over the knots that keep a row
    (b,), (chunk,) = bindings, made
    index = {problem.X[i, 0].get_id(): i for i in range(len(problem.X))}
    knots = np.array([index[v.get_id()] for v in b.variables()[::4]])
    pairs = [constrained_pairs(rects).index(pair) for pair in chunk.pairs]
    np.testing.assert_array_equal(b.evaluator().lower_bound(), floor[knots[chunk.knot_of_row]])
    window = reach[knots][:, pairs]
    assert np.all(window[chunk.keep] <= cfg.outline_pair_radius)
    assert np.all(window[~chunk.keep] > cfg.outline_pair_radius)
    dropped = np.setdiff1d(np.arange(1, 30), knots)  # interior knots with no row kept
    assert np.all(reach[dropped] > cfg.outline_pair_radius)
    assert problem.pruned and 0 < chunk.nout < rows[1:-1].size


def test_a_pruned_program_that_fails_is_solved_with_every_row_from_the_guess(site, plan, monkeypatch, outline_check):
    calls = []
    real = half_solve.solve_from

    def spy(problem, x0, u0, h0, cfg, extra):
        calls.append((problem.pruned, np.array(x0)))
        if len(calls) == 1:  # the pruned program stops at its first iteration: not solved
            return real(problem, x0, u0, h0, replace(cfg, max_iterations=1), extra)
        return real(problem, x0, u0, h0, cfg, extra)

    monkeypatch.setattr(half_solve, "solve_from", spy)
    half = plan(site, replace(CFG, outline_pair_radius=1.0))
    assert [pruned for pruned, _ in calls] == [True, False]
    np.testing.assert_array_equal(calls[1][1], calls[0][1])  # from the guess, not the failed point
    assert outline_check(site, half).violations() == []


def test_where_the_search_finds_no_path_the_local_guess_is_used(site, plan, monkeypatch, outline_check):
    def no_path(*args, **kw):
        raise PlanningError("search: no path (test)")

    monkeypatch.setattr(planner, "search_guess", no_path)
    half = plan(site)
    assert outline_check(site, half).violations() == []


def test_a_failed_warm_start_is_tried_again_cold(site, cold, plan, monkeypatch, outline_check):
    calls = []
    once = planner._plan_half_once

    def spy(*args, warm=None, **kw):
        calls.append(warm)
        if warm is not None:
            raise PlanningError("warm failed (test)")
        return once(*args, warm=warm, **kw)

    monkeypatch.setattr(planner, "_plan_half_once", spy)
    half = plan(site, warm=cold)
    assert calls[0] is cold and calls[1] is None and len(calls) == 2
    assert outline_check(site, half).violations() == []


def test_a_resampling_short_of_the_distance_is_solved_again_with_a_larger_margin(
    site, cold, plan, monkeypatch, outline_check
):
    seen = []
    once = planner._plan_half_once

    def spy(*args, warm=None, **kw):
        cfg = args[8]
        seen.append((cfg.resample_margin, warm))
        if len(seen) == 1:
            raise free_retry.ResampledShort("short (test)", cold)
        return once(*args, warm=warm, **kw)

    monkeypatch.setattr(planner, "_plan_half_once", spy)
    half = plan(site)
    assert seen[0] == (CFG.resample_margin, None)
    assert seen[1] == (free_retry.RESAMPLE_RETRY_MARGINS[0], cold)  # from the short half itself
    assert half.iterations >= cold.iterations  # the tries' sum
    assert outline_check(site, half).violations() == []


def test_a_half_short_at_the_last_margin_goes_on_to_the_next_start(site, cold, plan, monkeypatch, outline_check):
    """A warm start whose half stays short at the last margin too is planned from the cold first guess
    next, as any failed try is; before, the short half ended the tries (the points' clearance, retried
    only since 2026-12-24, lost its cold start so)."""
    seen = []
    once = planner._plan_half_once

    def spy(*args, warm=None, **kw):
        seen.append((args[8].resample_margin, warm))
        if len(seen) <= 2:  # short, and short again at the margin that covers its shortfall (the last)
            raise free_retry.ResampledShort("short (test)", cold, shortfall=1.0)
        return once(*args, warm=warm, **kw)

    monkeypatch.setattr(planner, "_plan_half_once", spy)
    half = plan(site, warm=cold)
    last = free_retry.RESAMPLE_RETRY_MARGINS[-1]
    assert seen == [(CFG.resample_margin, cold), (last, cold), (CFG.resample_margin, None)]  # then the cold start
    assert outline_check(site, half).violations() == []


def test_a_retry_s_margin_covers_the_shortfall_up_to_the_last_margin():
    """The next try's margin: the next of RESAMPLE_RETRY_MARGINS, or the try's margin plus its knots'
    shortfall and the extra where that is more, never past the last; none after the last."""
    first, last = free_retry.RESAMPLE_RETRY_MARGINS[0], free_retry.RESAMPLE_RETRY_MARGINS[-1]
    extra = free_retry.RESAMPLE_SHORTFALL_EXTRA
    assert free_retry.retry_margin(CFG.resample_margin, 0.0) == first
    assert free_retry.retry_margin(CFG.resample_margin, 0.05) == pytest.approx(CFG.resample_margin + 0.05 + extra)
    assert free_retry.retry_margin(CFG.resample_margin, 1.0) == last
    assert free_retry.retry_margin(first, 0.0) == last
    assert free_retry.retry_margin(last, 0.0) is None


def test_the_iteration_count_is_read_from_either_solver_s_file(tmp_path):
    ipopt = tmp_path / "ipopt.out"
    ipopt.write_text("...\nNumber of Iterations....: 42\n")
    snopt = tmp_path / "snopt.out"
    snopt.write_text(" No. of iterations                 310   Objective  1.0\n No. of major iterations  17   Linear\n")
    assert half_solve.iterations_from(str(ipopt)) == 42
    assert half_solve.iterations_from(str(snopt)) == 17
    assert half_solve.iterations_from(str(tmp_path / "missing")) is None


def test_a_warm_start_keeps_the_rows_within_the_warm_radius_and_plans_the_same_half(
    site, cold, plan, monkeypatch, outline_check
):
    radii = []
    build = planner.build_half_program

    def recorded(*args, **kw):
        radii.append(args[7].outline_pair_radius)
        return build(*args, **kw)

    monkeypatch.setattr(planner, "build_half_program", recorded)
    again = plan(site)
    assert radii[0] == CFG.outline_pair_radius
    radii.clear()
    warm = plan(site, warm=cold)
    assert radii[0] == CFG.warm_pair_radius < CFG.outline_pair_radius
    assert outline_check(site, warm).violations() == []
    assert warm.N == again.N == cold.N  # the same half, to the knot
    np.testing.assert_allclose(warm.x, cold.x, atol=0.05)
