"""Replanning a plan by the outline (issue 25): the rest keeps what the plan in force keeps, the frames
``outline_safety_distance`` from every obstacle, checked by the exact rule at the knots and between them.

On the shipped default site planned by the outline (``default_plan``, the default planner options)."""

import numpy as np
import pytest

from wl_drake.model import kept_clearances
from wl_drake.planning import point_clearances, replan_rest, verify_half
from wl_drake.planning.rest_program import RECOVERY_KNOTS, _SoftOutline, knot_clearances

pytestmark = pytest.mark.loop

# As tests/planning/test_replan.py: the plan and the replan stop at IPOPT's tolerances (1e-4, 1e-2), so
# they agree to that order; another local optimum is metres away. Measured here: at most 7e-4 m.
POSITION_TOL = 5e-3  # m
DYNAMICS_TOL = 1e-6  # Euler defect, as verify_half's check
CLEARANCE_TOL = 1e-3  # m, as the outline check's TOL


def _goal(scenario, half):
    return np.asarray((scenario.unloading_pose, scenario.loading_pose)[half], float)


def _outline_check(new, x_start, goal, scenario, floor=None):
    """verify_half by the outline: the knots and the samples between them at the log rate."""
    n = len(new.x) - 1
    check = verify_half(
        new,
        x_start,
        goal,
        scenario.vehicle,
        scenario.rectangles(),
        scenario.safety_distance,
        collision_model="outline",
        outline_safety_distance=scenario.outline_safety_distance,
    )
    assert check.dynamics_residual <= DYNAMICS_TOL
    if floor is None:
        assert check.outline.problems == []
    else:  # regaining D: the knots above the floor, D after the recovery window
        clear = knot_clearances(new.x, scenario.vehicle, scenario.rectangles(), outline=True)
        assert clear.min() >= floor - CLEARANCE_TOL
        assert clear[RECOVERY_KNOTS + 1 :].min(initial=np.inf) >= scenario.outline_safety_distance - CLEARANCE_TOL
        assert check.outline.min_between_clearance > 0.0  # no frame inside an obstacle between the knots
    assert n == len(new.u) - 1


def _perturbed(x, lateral, heading):
    out = np.array(x, dtype=float)
    out[:2] += lateral * np.array([-np.sin(x[2]), np.cos(x[2])])
    out[2] += heading
    return out


def test_the_default_plan_is_by_the_outline(default_plan):
    assert default_plan.collision_model == "outline"  # the premise of this module


@pytest.mark.parametrize("half, k", [(0, 25), (1, 40)])
def test_replan_from_the_planned_state_reproduces_the_rest_by_the_outline(default_scenario, default_plan, half, k):
    """Bellman on the outline's program: the tail of the optimum is the optimum of the tail, so the
    replan's rows are the planner's (a replan by the points would find another path)."""
    old = default_plan.halves[half]
    r = replan_rest(default_plan, half, k, old.x[k], old.u[k], default_scenario)
    assert r.success, r.reason
    assert r.knots == old.N - k and r.recovery_knots == 0
    assert np.abs(r.half.x[:, :2] - old.x[k:, :2]).max() <= POSITION_TOL
    _outline_check(r.half, old.x[k], _goal(default_scenario, half), default_scenario)
    # The half's reports keep their meanings: the axle points' clearance, the frames' beside it.
    rects = default_scenario.rectangles()
    assert r.half.min_clearance_m == pytest.approx(point_clearances(r.half.x, default_scenario.vehicle, rects).min())
    assert r.half.min_frame_clearance_m >= default_scenario.outline_safety_distance - CLEARANCE_TOL


@pytest.mark.parametrize("half, k, lateral, heading", [(0, 60, -0.4, -0.08), (1, 40, -0.4, -0.08)])
def test_a_perturbed_replan_keeps_every_frame_the_outline_distance(
    default_scenario, default_plan, half, k, lateral, heading
):
    old = default_plan.halves[half]
    x_start = _perturbed(old.x[k], lateral, heading)
    start = knot_clearances(x_start[None], default_scenario.vehicle, default_scenario.rectangles(), outline=True)
    assert start[0] >= default_scenario.outline_safety_distance  # nothing to regain: D is hard from knot 1
    r = replan_rest(default_plan, half, k, x_start, old.u[k], default_scenario)
    assert r.success, r.reason
    assert np.array_equal(r.half.x[0], x_start)
    _outline_check(r.half, x_start, _goal(default_scenario, half), default_scenario)


def test_a_start_inside_the_outline_distance_regains_it_above_the_floor(default_scenario, default_plan):
    """Where the plan's frames keep exactly D from an obstacle, 0.3 m towards it: the rest regains D by
    the outline within the recovery window and never goes below the floor."""
    p, rects, D = default_scenario.vehicle, default_scenario.rectangles(), default_scenario.outline_safety_distance
    old = default_plan.halves[0]
    clear = knot_clearances(old.x, p, rects, outline=True)
    k = int(np.argmin(clear[1:-1])) + 1
    assert clear[k] == pytest.approx(D, abs=1e-3)  # an active outline row of the plan
    side = -1.0 if knot_clearances(_perturbed(old.x[k], 0.01, 0.0)[None], p, rects, True)[0] < clear[k] else 1.0
    x_start = _perturbed(old.x[k], -0.3 * side, 0.0)
    assert knot_clearances(x_start[None], p, rects, True)[0] < D - 0.15
    floor = 0.1
    r = replan_rest(default_plan, 0, k, x_start, old.u[k], default_scenario, floor=floor)
    assert r.success, r.reason
    assert r.recovery_knots > 0
    _outline_check(r.half, x_start, _goal(default_scenario, 0), default_scenario, floor=floor)
    # With the floor at D there is nothing to recover with: a failure with its reason.
    r = replan_rest(default_plan, 0, k, x_start, old.u[k], default_scenario, floor=D)
    assert not r.success and "floor" in r.reason


def test_a_result_near_a_screened_out_pair_is_solved_again_with_every_pair(default_scenario, default_plan, monkeypatch):
    """The rows are built only for the pairs the guess brings near (``OUTLINE_SCREEN_DISTANCE``); a
    lengthened rest's re-approach guess is far from its result, which then passed a frame 2 mm inside D
    by a left-out pair (half 0, knot 66, of scripts/bench_replan.py's draws). It is solved again, from
    itself, with every pair, and found."""
    from wl_drake.planning import rest_program

    screens = []
    run = rest_program._run

    def recorded(*args, **kw):
        screens.append(args[12] if len(args) > 12 else kw.get("screen", np.inf))
        return run(*args, **kw)

    monkeypatch.setattr(rest_program, "_run", recorded)
    old = default_plan.halves[0]
    x_start = _perturbed(old.x[66], 0.35740427658756935, -0.09328288493890713)
    r = replan_rest(default_plan, 0, 66, x_start, old.u[66], default_scenario)
    assert r.success, r.reason
    assert np.inf in screens  # the second solve, every pair
    assert r.knots > old.N - 66  # lengthened: the re-approach
    _outline_check(r.half, x_start, _goal(default_scenario, 0), default_scenario, floor=0.0)


def test_the_floor_is_bounded_by_the_plans_own_safety_distance(default_scenario, default_plan):
    old = default_plan.halves[0]
    with pytest.raises(ValueError, match=r"floor: .*0\.5"):  # the outline's D, not the points' 1.0 m
        replan_rest(default_plan, 0, 10, old.x[10], old.u[10], default_scenario, floor=0.8)


def test_knot_clearances_by_the_outline_are_the_kept_pairs_exact_distance(default_scenario, default_plan):
    x = default_plan.halves[0].x[::10]
    p, rects = default_scenario.vehicle, default_scenario.rectangles()
    np.testing.assert_array_equal(knot_clearances(x, p, rects, outline=True), kept_clearances(x, p, rects).min(axis=1))


def test_soft_outline_rows_jacobian_is_the_difference_quotient(default_scenario):
    """The replan's soft outline rows ``row(x_i) + s_i`` hand IPOPT the Jacobian of their values, states
    and slacks, through AutoDiffXd (central differences of the float evaluation)."""
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    from wl_drake.optim import constrained_pairs

    p, rects, k = default_scenario.vehicle, default_scenario.rectangles(), 3
    rows = _SoftOutline(k, p, rects, constrained_pairs(rects))
    pile = rects[0]
    rng = np.random.default_rng(5)
    # Near the pile, at angles where a corner of the frames is each pair's nearest point.
    base = np.array([pile.center[0] - 6.0, pile.center[1] - 3.0, 0.5, 0.2])
    z = np.concatenate([(base + rng.normal(0.0, [0.5, 0.5, 0.2, 0.1], (k, 4))).ravel(), rng.uniform(0, 0.4, k)])
    ad = rows(InitializeAutoDiff(z).ravel())
    np.testing.assert_allclose(ExtractValue(ad).ravel(), rows(z), atol=1e-12)
    h = 1e-6
    fd = np.column_stack([(rows(z + h * e) - rows(z - h * e)) / (2 * h) for e in np.eye(len(z))])
    J = ExtractGradient(ad)
    np.testing.assert_allclose(J, fd, atol=1e-5)
    assert np.abs(J[:, 4 * k :]).sum() == rows.nout  # each row: + its knot's slack, once
    declared = np.zeros_like(J, dtype=bool)
    declared[tuple(np.array(rows.sparsity).T)] = True
    assert not np.any(J[~declared])
