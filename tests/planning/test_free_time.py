"""Free final time, resampling at Ts, warm starts and the outline's verification, on reduced problems."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydrake.solvers import IpoptSolver

from wl_drake.cli.options import settings_from_args
from wl_drake.cli.parser import build_parser
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import ipopt_options
from wl_drake.planning import (
    Plan,
    PlanHalf,
    PlannerOptions,
    build_half_program,
    driving_direction,
    load_plan,
    plan_half,
    verify_half,
)
from wl_drake.planning.cusps import cusp_count
from wl_drake.planning.free_time import outline_keep, resample, rollout, warm_guess
from wl_drake.planning.half_program import DEFAULT_COLLISION_MODEL
from wl_drake.planning.outline_check import check_outline
from wl_drake.planning.plan import min_frame_clearance
from wl_drake.site import load_scenario, resolve_scenario
from wl_drake.site.truck import TruckPose, place_truck, site_truck_pose

pytestmark = pytest.mark.loop

DATA = Path(__file__).parent / "data"

P = VehicleParams(L_f=1.6, L_r=1.6, v_max=2.5, gdot_max=0.25, gamma_max=0.4)


def _free_straight(length: float, N: int):
    """The free-time program of a straight drive of ``length`` m without obstacles, solved: (x, u, h)."""
    cfg = PlannerOptions(timing="free", time_weight=1e4, knot_interval_bounds=(0.02, 1.0))
    start, goal = np.zeros(4), np.array([length, 0.0, 0.0, 0.0])
    problem = build_half_program(start, goal, N, 0.2, P, [], 1.0, cfg)
    prog = problem.prog
    guess = np.zeros(prog.num_vars())
    x0 = np.linspace(start, goal, N + 1)
    h0 = length / (0.5 * P.v_max) / N
    u0 = np.zeros((N + 1, 2))
    u0[1:-1, 0] = 0.5 * P.v_max
    prog.SetDecisionVariableValueInVector(problem.X, x0, guess)
    prog.SetDecisionVariableValueInVector(problem.U, u0, guess)
    prog.SetDecisionVariableValueInVector(problem.D, np.diff(u0, axis=0) * np.asarray(cfg.R_d), guess)
    prog.SetDecisionVariableValueInVector(problem.H, [h0], guess)
    result = IpoptSolver().Solve(prog, guess, ipopt_options(tol=1e-6, max_iter=500))
    assert result.is_success()
    (h,) = result.GetSolution(problem.H)  # one interval: no gears given
    return result.GetSolution(problem.X), result.GetSolution(problem.U), float(h)


@pytest.fixture(scope="module")
def straight():
    return _free_straight(30.0, 80)


def test_free_time_on_a_straight_is_the_minimum_time_within_two_percent(straight):
    x, u, h = straight
    L, v, a = 30.0, P.v_max, P.a_max
    t_min = L / v + v / a  # rest to rest: accelerate at a_max to v_max, cruise, brake (L >= v^2 / a)
    T = h * (len(x) - 1)
    assert t_min <= T <= 1.02 * t_min
    assert np.abs(np.diff(u[:, 0])).max() <= a * h + 1e-6  # the rate limit scaled with h


def test_a_resampled_half_is_euler_consistent_at_ts_and_within_the_limits(straight):
    x, u, h = straight
    Ts = 0.2
    xs, us = resample(x, u, h, Ts, P, x[-1])
    half = PlanHalf("straight", np.arange(len(xs)) * Ts, xs, us, driving_direction(us[:, 0]))
    check = verify_half(half, x[0], x[-1], P, [], 1.0)
    assert check.dynamics_residual <= 1e-9
    assert check.endpoint_error <= 1e-9
    assert check.bound_excess <= 1e-6 and check.rate_excess <= 1e-6
    assert (len(xs) - 2) * Ts < h * (len(x) - 1) <= (len(xs) - 1) * Ts  # N' = ceil(T / Ts)
    np.testing.assert_allclose(rollout(xs[0], us, Ts, P)[:-1], xs[:-1], atol=1e-12)


@pytest.mark.parametrize("beyond, knots_less", [(0.1, 0), (0.2, 0), (0.5, -1)])
def test_a_half_just_past_a_whole_number_of_knots_is_resampled_onto_it(straight, beyond, knots_less):
    """T at most ROUND_DOWN Ts past n Ts is tried on n knots (a little faster, within the limits), else
    ceil(T / Ts). The straight slowed to last (n + beyond) Ts: eq. (3) is linear in u, so u / c at h c
    is the same path."""
    x, u, h = straight
    Ts = 0.2
    n = math.ceil(h * (len(x) - 1) / Ts) + 1
    c = (n + beyond) * Ts / (h * (len(x) - 1))
    xs, us = resample(x, u / c, h * c, Ts, P, x[-1])
    assert len(xs) - 1 == n - knots_less
    check = verify_half(
        PlanHalf("straight", np.arange(len(xs)) * Ts, xs, us, driving_direction(us[:, 0])), x[0], x[-1], P, [], 1.0
    )
    assert check.dynamics_residual <= 1e-9 and check.endpoint_error <= 1e-9
    assert check.bound_excess <= 1e-6 and check.rate_excess <= 1e-6


def test_a_round_down_that_cannot_keep_the_outline_gives_way_to_the_next_count(straight):
    """Rows below the verifier's distance that no step can lift (a zero gradient: the QP with them is
    infeasible) refuse the round-down count at once; the last count is stepped without them, as before."""
    x, u, h = straight
    Ts = 0.2
    n = math.ceil(h * (len(x) - 1) / Ts) + 1
    c = (n + 0.1) * Ts / (h * (len(x) - 1))  # 0.1 Ts past n knots: n is tried first

    def unliftable(xs):
        return np.zeros((len(xs), 1)), np.zeros((len(xs), 1, 4)), 1.0

    xs, us = resample(x, u / c, h * c, Ts, P, x[-1], keep=unliftable)
    assert len(xs) - 1 == n + 1  # not the round-down's n: its steps would keep nothing
    np.testing.assert_allclose(rollout(xs[0], us, Ts, P)[:-1], xs[:-1], atol=1e-12)
    np.testing.assert_allclose(xs[-1], x[-1], atol=1e-9)
    xs, _ = resample(x, u / c, h * c, Ts, P, x[-1], keep=unliftable, round_down=False)
    assert len(xs) - 1 == n + 1  # one count only: stepped without the rows, not refused


@pytest.fixture(scope="module")
def small_site(truck_only_site):
    """The reduced site (conftest's ``truck_only_site``) and 30 free knots."""
    return truck_only_site, PlannerOptions(timing="free", free_knots=30)


@pytest.fixture(scope="module")
def cold(small_site, pile_to_truck):
    return pile_to_truck(*small_site)


def test_a_free_time_half_is_planned_at_ts_and_verified_by_the_outline(small_site, cold, outline_check):
    site, _ = small_site
    assert np.allclose(np.diff(cold.t), site.planner.Ts)
    check = outline_check(site, cold)
    assert check.violations() == []
    assert check.outline.min_knot_clearance >= site.outline_safety_distance - 1e-3
    assert cold.N * site.planner.Ts < 16.0  # far below the paper's 20 s


def test_cold_and_warm_solutions_agree(small_site, cold, pile_to_truck):
    site, cfg = small_site
    warm = pile_to_truck(site, cfg, warm=cold)
    assert abs(warm.N - cold.N) <= 1  # the duration to a knot of Ts
    n = min(warm.N, cold.N)
    assert np.abs(warm.x[:n, :2] - cold.x[:n, :2]).max() < 0.10  # m
    assert warm.iterations < cold.iterations


def test_a_minimum_duration_lengthens_a_free_time_half_to_it(small_site, cold, pile_to_truck, outline_check):
    """The boom's lift time (issue 29) as ``sum h >= T_min``: a half that would be shorter lasts T_min,
    to the knot of Ts it is resampled onto, and still verifies by the outline."""
    site, cfg = small_site
    Ts = site.planner.Ts
    t_min = cold.N * Ts + 2.0  # at +1 and +3 s the resampling at Ts fails (h 0.35-0.5 s): shift_cycle's fallback
    longer = pile_to_truck(site, cfg, min_duration_s=t_min)
    assert t_min - 1e-9 <= longer.N * Ts < t_min + Ts + 1e-9  # as short as the bound lets it be
    assert outline_check(site, longer).violations() == []
    # A bound the half already keeps changes nothing.
    same = pile_to_truck(site, cfg, min_duration_s=cold.N * Ts - 2.0)
    assert same.N == cold.N


@pytest.mark.parametrize("t_min, words", [(-1.0, "finite duration >= 0"), (math.inf, "finite"), (1e3, "beyond")])
def test_a_minimum_duration_out_of_range_is_refused_by_name(small_site, pile_to_truck, t_min, words):
    site, cfg = small_site
    with pytest.raises(ValueError, match=rf"min_duration_s: .*{words}"):
        pile_to_truck(site, cfg, min_duration_s=t_min)


def test_a_warm_start_from_the_programs_own_knots_starts_at_its_optimum(small_site, cold, pile_to_truck):
    """The program's knots are kept on the half (in memory, not in files): warm from them on the same
    site SNOPT has nothing to do; a half read from a file (no knots) is warm-started by resampling."""
    site, cfg = small_site
    assert cold.program_knots is not None and len(cold.program_knots[0]) == cfg.free_knots + 1
    again = pile_to_truck(site, cfg, warm=cold)
    assert again.iterations <= 1 < cold.iterations
    np.testing.assert_allclose(again.x, cold.x, atol=1e-6)
    assert "program_knots" not in cold.to_dict()
    from_file = PlanHalf.from_dict(json.loads(json.dumps(cold.to_dict())))
    assert from_file.program_knots is None
    assert abs(pile_to_truck(site, cfg, warm=from_file).N - cold.N) <= 1


def test_a_warm_guess_moves_with_the_goal():
    t = np.linspace(0.0, 10.0, 51)
    x = np.column_stack([t, np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)])
    u = np.column_stack([np.ones_like(t), np.zeros_like(t)])
    old = PlanHalf("h", t, x, u, np.ones(51, dtype=int))
    goal = np.array([10.5, 0.2, 0.0, 0.0])
    xw, uw, h = warm_guess(old, x[0], goal, 20)
    np.testing.assert_array_equal(xw[0], x[0])
    np.testing.assert_array_equal(xw[-1], goal)
    assert h == pytest.approx(0.5 * np.hypot(10.5, 0.2) / 10.0)  # the speeds kept over the longer path
    np.testing.assert_allclose(xw[10, :2], [5.25, 0.1])  # half the goal's offset halfway
    assert uw[0].tolist() == [0.0, 0.0] and uw[-1].tolist() == [0.0, 0.0]


def test_a_warm_guess_moves_the_leg_of_the_moved_end_and_keeps_the_cusp():
    # 5 m in reverse along -x, then 5 m forward along +y: the cusp at knot 25 (t = 5 s).
    t = np.linspace(0.0, 10.0, 51)
    first = t <= 5.0
    x = np.column_stack([np.where(first, -t, -5.0), np.where(first, 0.0, t - 5.0), np.zeros(51), np.zeros(51)])
    u = np.column_stack([np.where(t < 5.0, -1.0, 1.0), np.zeros(51)])
    old = PlanHalf("h", t, x, u, np.where(t < 5.0, -1, 1), program_knots=(t, x, u))
    start = x[0] + [0.0, 0.3, 0.0, 0.0]
    xw, uw, h = warm_guess(old, start, x[-1], 50)
    np.testing.assert_allclose(xw[:26, 1], 0.3 * (1.0 - t[:26] / 5.0), atol=1e-12)  # the first leg fades it out
    np.testing.assert_array_equal(xw[25:], x[25:])  # the cusp and the goal's leg stay
    # each leg's interval at its speeds: the first 0.3 m across its 5 m, the second as it was
    np.testing.assert_allclose(h, [0.2 * np.hypot(5.0, 0.3) / 5.0, 0.2])


def test_the_outline_check_catches_a_collision_between_knots_naming_time_part_and_obstacle():
    # Steps of 10 m past a rock in the way: 0.6 m from the bucket at the first knot and from the rear
    # frame at the second, driven through between them.
    Ts = 4.0
    t = np.arange(3) * Ts
    x = np.column_stack([[-10.0, 0.0, 10.0], np.zeros(3), np.zeros(3), np.zeros(3)])
    u = np.array([[2.5, 0.0], [2.5, 0.0], [0.0, 0.0]])
    rock = Rectangle((-3.0, 0.0), (2.0, 1.0), 0.0, "rock", False)
    check = check_outline(t, x, u, P, [rock], 0.5)
    assert check.min_knot_clearance == pytest.approx(0.6)
    assert check.min_between_clearance < 0.0
    (problem,) = check.problems
    assert problem.startswith("outline between knots: at t = ") and "'rock'" in problem
    assert any(part in problem for part in ("rear_frame", "front_frame", "bucket"))


def test_a_free_outline_plan_file_loads_with_halves_of_their_own_length(small_site, cold, tmp_path):
    site, _ = small_site
    short = replace(cold, t=cold.t[:-5], x=cold.x[:-5], u=cold.u[:-5], direction=cold.direction[:-5])
    plan = Plan(site.name, site.sha256(), site.planner.Ts, site.planner.N, {}, [cold, short])
    plan.collision_model, plan.timing = "outline", "free"
    doc = json.loads(plan.save(tmp_path / "plan.json").read_text())
    assert doc["collision_model"] == "outline" and doc["timing"] == "free"
    again = load_plan(tmp_path / "plan.json")
    assert (again.collision_model, again.timing) == ("outline", "free")
    assert [h.N for h in again.halves] == [cold.N, cold.N - 5]
    # The paper's plans keep their files: no new key for points and fixed timing.
    plan.collision_model, plan.timing = "points", "fixed"
    assert not {"collision_model", "timing"} & set(plan.to_dict())


def test_the_cli_takes_the_collision_model_and_the_timing():
    parser = build_parser()
    for command in ("plan", "run", "compare"):
        args = parser.parse_args([command, "--out", "x", "--collision-model", "outline", "--timing", "free"])
        assert (args.collision_model, args.timing) == ("outline", "free")
        default = parser.parse_args([command, "--out", "x"])
        assert default.timing == "fixed" and default.collision_model is None  # DEFAULT_COLLISION_MODEL
    assert PlannerOptions().collision_model == DEFAULT_COLLISION_MODEL == "outline"
    # One model for a run: the flag sets the supervisor's with the planner's.
    args = parser.parse_args(["run", "--out", "x", "--collision-model", "points"])
    assert settings_from_args(args).supervisor.collision_model == "points"
    assert settings_from_args(parser.parse_args(["run", "--out", "x"])).supervisor.collision_model == "outline"


def test_the_resampling_keeps_each_knots_speed_in_its_gear():
    """The program's solution of the quarry's pile -> truck with the truck moved 0.5 m in +y (one cusp;
    recorded 2026-12-24): unbounded in sign, a Gauss-Newton step took the last moving knot's speed to
    -0.065 m/s to land on the goal, and the plan had two cusps."""
    case = np.load(DATA / "quarry_plus_y_pile_to_truck_program.npz")
    p = load_scenario(resolve_scenario("quarry")).vehicle
    assert cusp_count(case["u"][:, 0]) == 1
    xs, us = resample(case["x"], case["u"], case["t"], float(case["Ts"]), p, case["goal"])
    np.testing.assert_allclose(xs[-1], case["goal"], atol=1e-9)
    assert cusp_count(us[:, 0]) == 1
    gear = driving_direction(us[:, 0])
    assert np.all(us[:, 0] * gear >= -1e-12)  # no knot drives against its gear, however slowly


def test_the_resampling_keeps_the_outline_rows_above_their_floor_at_the_knots():
    """The recorded quarry half (program knots 0.550 m from every obstacle) resamples to 0.519 m at Ts; with
    the rows kept above 0.53 m the steps take the knots there, on eq. (3) at Ts, to the goal, within the limits."""
    case = np.load(DATA / "quarry_plus_y_pile_to_truck_program.npz")
    site = load_scenario(resolve_scenario("quarry"))
    truck = site_truck_pose(site)
    rects = place_truck(site, TruckPose(truck.x, truck.y + 0.5, truck.yaw)).rectangles()
    p, Ts = site.vehicle, float(case["Ts"])
    args = (case["x"], case["u"], case["t"], Ts, p, case["goal"])
    plain = resample(*args)
    kept = resample(*args, keep=outline_keep(p, rects, 0.53))
    assert min_frame_clearance(plain[0], p, rects) < 0.525  # the floor is above what the plain one keeps
    xs, us = kept
    assert min_frame_clearance(xs, p, rects) >= 0.53 - 1e-3
    np.testing.assert_allclose(xs[-1], case["goal"], atol=1e-9)
    np.testing.assert_allclose(rollout(xs[0], us, Ts, p)[:-1], xs[:-1], atol=1e-9)  # eq. (3) at Ts
    assert np.abs(us[:, 0]).max() <= p.v_max + 1e-9 and np.abs(xs[:, 3]).max() <= p.gamma_max + 1e-9
    assert (np.abs(np.diff(us, axis=0)) <= p.input_rate_max * Ts + 1e-9).all()


def test_a_speed_margin_plans_the_half_within_the_reduced_limits_on_a_spare_knot_where_it_must():
    """``PlannerOptions.speed_margin`` (``wl-drake plan --speed-margin``): the default site's truck -> pile
    under 0.2, whose time-optimal solution at 2.0 m/s left the resampling no room on 63 knots of Ts
    (2026-12-24), lands on one knot more, verified against the machine's limits and within the reduced ones."""
    site = load_scenario("default")
    cfg = PlannerOptions(timing="free", speed_margin=0.2)
    args = ("truck_to_pile", site.unloading_pose, site.loading_pose, site.planner.N, site.planner.Ts, site.vehicle)
    half = plan_half(*args, site.rectangles(), site.safety_distance, cfg, outline_safety_distance=0.5)
    assert np.abs(half.u[:, 0]).max() <= 0.8 * site.vehicle.v_max + 1e-6
    assert np.abs(np.diff(half.u[:, 0])).max() <= 0.8 * site.vehicle.a_max * site.planner.Ts + 1e-6
    fast = plan_half(
        *args, site.rectangles(), site.safety_distance, replace(cfg, speed_margin=0.0), outline_safety_distance=0.5
    )
    assert half.N > fast.N  # slower than at the machine's limits
    with pytest.raises(ValueError, match="speed_margin: must be in"):
        PlannerOptions(speed_margin=0.6).validate(site.vehicle)
