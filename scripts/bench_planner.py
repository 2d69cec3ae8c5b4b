"""Benchmark the loading-cycle planner: median time per half, IPOPT iterations, final cost.

Prints figures (no pass/fail); reference on this machine class: CasADi + IPOPT with exact
Hessians takes 0.33 s (32 iterations, cost 99.75) and 0.85 s (72 iterations, cost 100.72).

``--free`` (issue 26): per site and half, the free-time planner (one solve, resampled at Ts) against the
shortest-half search (reference): wall medians, durations, a warm start after the truck moved 0.5 m
(+y; ``--moves all``: each of +-x and +-y, and their median), and the first guess's time::

    python scripts/bench_planner.py --free --collision-model outline --sites default quarry
    python scripts/bench_planner.py --free --no-reference --moves all    # the edit loop: no search
    python scripts/bench_planner.py --free --no-reference --moves all --perturb 6   # the spread of iterations

``--perturb K``: each warm start K times, from the previous half's program knots moved by 1e-9 (seeded):
one warm start's SNOPT iteration count is chaotic (a 1e-16 change of the guess moved one from 17 to 45,
docs/planner.md), so the column ``it`` is then the median over the K, with the range after the row.
"""

import argparse
import sys
import time
from dataclasses import replace

import numpy as np

from wl_drake.errors import PlanningError
from wl_drake.planning import HALF_NAMES, PlannerOptions, plan_half
from wl_drake.planning.free_time import cold_guess
from wl_drake.planning.search import search_guess
from wl_drake.planning.shortest import plan_half_shortest
from wl_drake.site import load_scenario, resolve_scenario
from wl_drake.site.truck import TruckPose, place_truck, site_truck_pose

CASADI_EXACT_HESSIAN = {"pile_to_truck": (0.33, 32, 99.75), "truck_to_pile": (0.85, 72, 100.72)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=None, help="scenario file or shipped name (default: default)")
    parser.add_argument("--repeats", type=int, default=3, help="solves per half (default: 3)")
    parser.add_argument(
        "--solver",
        choices=("auto", "ipopt", "snopt"),
        default="auto",
        help="NLP solver (default: auto, PlannerOptions.solver)",
    )
    parser.add_argument(
        "--ablation", action="store_true", help="also time each tuned choice switched off, one at a time (IPOPT only)"
    )
    parser.add_argument("--free", action="store_true", help="free time against the shortest search (issue 26)")
    parser.add_argument("--collision-model", choices=("outline", "points"), default="outline")
    parser.add_argument("--sites", nargs="+", default=["default", "quarry"], help="sites of --free")
    parser.add_argument(
        "--move-unloading",
        type=float,
        default=0.0,
        metavar="DX",
        help="move the unloading pose DX m along x (a layout the outline can plan; default 0)",
    )
    parser.add_argument(
        "--no-reference", action="store_true", help="--free without the shortest-half search (its columns '-')"
    )
    parser.add_argument(
        "--moves",
        choices=("+y", "all"),
        default="+y",
        help="--free's truck moves of 0.5 m for the warm start: +y (issue 26's), or all of +-x, +-y (default +y)",
    )
    parser.add_argument(
        "--perturb",
        type=int,
        default=0,
        metavar="K",
        help="--free's warm starts K times each, from the last half moved by 1e-9 (seeded): the median iterations",
    )
    args = parser.parse_args(argv)
    if args.perturb < 0:
        parser.error(f"--perturb must be at least 0 (got {args.perturb})")
    if args.free:
        return bench_free(args)
    s = load_scenario(resolve_scenario(args.scenario))
    ends = [(s.loading_pose, s.unloading_pose), (s.unloading_pose, s.loading_pose)]
    print(f"scenario {s.name}, N = {s.planner.N}, Ts = {s.planner.Ts}, solver {args.solver}, {args.repeats} repeats")
    print(
        f"{'half':<14} {'median s':>9} {'min s':>7} {'iters':>6} {'cost':>8}   CasADi exact-Hessian ref (s, iters, cost)"
    )
    for name, (a, b) in zip(HALF_NAMES, ends):
        runs = [
            plan_half(
                name,
                a,
                b,
                s.planner.N,
                s.planner.Ts,
                s.vehicle,
                s.rectangles(),
                s.safety_distance,
                PlannerOptions(solver=args.solver),
            )
            for _ in range(args.repeats)
        ]
        times = [h.solve_time_s for h in runs]
        ref = CASADI_EXACT_HESSIAN.get(name) if s.name == "default" else None
        ref_txt = f"{ref[0]:.2f} s, {ref[1]}, {ref[2]:.2f}  (ratio {np.median(times) / ref[0]:.1f}x)" if ref else "-"
        print(
            f"{name:<14} {np.median(times):9.2f} {min(times):7.2f} {str(runs[0].iterations):>6} {runs[0].cost:8.2f}   {ref_txt}"
        )
    if args.ablation:
        ablation(s, ends, args.repeats)
    return 0


ABLATIONS = {
    "tuned (default)": {},
    "L-BFGS init scalar1 (IPOPT default)": {"ipopt_overrides": {"limited_memory_initialization": "scalar1"}},
    "SPRAL default scaling/nemin": {"ipopt_overrides": {"spral_scaling": "matching", "spral_nemin": 32}},
    "bound_push/frac IPOPT default": {"ipopt_overrides": {"bound_push": 1e-2, "bound_frac": 1e-2}},
    "one knot per binding": {"knots_per_binding": 1},
    "no declared sparsity": {"declare_sparsity": False},
    "plain cost (not lifted), 40 s cap": {"lift_rates": False, "ipopt_overrides": {"max_wall_time": 40.0}},
}


def ablation(s, ends, repeats) -> None:
    print()
    print("ablation: each tuned choice switched off alone (median over repeats, both halves)")
    print(f"{'configuration':<38} {'p2t s':>7} {'it':>5} {'t2p s':>7} {'it':>5}  status")
    for label, kw in ABLATIONS.items():
        row, statuses = [], []
        for name, (a, b) in zip(HALF_NAMES, ends):
            times, its = [], None
            for _ in range(repeats if "40 s" not in label else 1):
                try:
                    h = plan_half(
                        name,
                        a,
                        b,
                        s.planner.N,
                        s.planner.Ts,
                        s.vehicle,
                        s.rectangles(),
                        s.safety_distance,
                        PlannerOptions(**kw),
                    )
                    times.append(h.solve_time_s)
                    its = h.iterations
                    statuses.append(h.status)
                except Exception as e:  # noqa: BLE001 - a failed configuration is a result here
                    msg = str(e)
                    statuses.append(msg[msg.find("status") : msg.find(" after")] if "status" in msg else "failed")
                    times.append(float("nan"))
            row += [np.nanmedian(times) if np.any(np.isfinite(times)) else float("nan"), its]
        print(
            f"{label:<38} {row[0]:7.2f} {str(row[1]):>5} {row[2]:7.2f} {str(row[3]):>5}  {', '.join(sorted(set(statuses)))}"
        )


def _timed(fn, *args, **kw):
    """(fn's result or None, wall time (s), the planner's message when it failed)."""
    t0 = time.perf_counter()
    try:
        return fn(*args, **kw), time.perf_counter() - t0, ""
    except PlanningError as e:
        return None, time.perf_counter() - t0, str(e)


PERTURBATION = 1e-9
"""Size of ``--perturb``'s moves of the program knots' states (m, rad): far below any tolerance."""


def _perturbed(half, seed: int):
    """``half`` with its program knots' states moved by :data:`PERTURBATION` times a seeded normal draw."""
    t, x, u = half.program_knots
    x = np.asarray(x) + PERTURBATION * np.random.default_rng(seed).standard_normal(np.shape(x))
    return replace(half, program_knots=(t, x, u))


def _spread(values) -> str:
    """'a' when all are equal (to 1e-9), else 'min-max'."""
    lo, hi = min(values), max(values)
    return f"{lo:.2f}" if hi - lo < 1e-9 else f"{lo:.2f}-{hi:.2f}"


MOVES = {"+y": (0.0, 0.5), "-y": (0.0, -0.5), "+x": (0.5, 0.0), "-x": (-0.5, 0.0)}
"""Truck moves (m, in the site's frame) after which a warm start is timed."""


def bench_free(args) -> int:
    """The table of issue 26's targets (module docstring)."""
    cfg = PlannerOptions(collision_model=args.collision_model, timing="free", solver=args.solver)
    # The reference: the shift's shortest-half search as issue 26 measured it (IPOPT, 300 iterations a try).
    fixed = replace(cfg, timing="fixed", max_iterations=300, solver="ipopt")
    moves = ["+y"] if args.moves == "+y" else list(MOVES)
    print(
        f"collision model {cfg.collision_model}, free time ({cfg.solver_name().upper()}, first guess {cfg.first_guess}): "
        f"{cfg.free_knots} knots, w_T = {cfg.time_weight:g}, "
        f"{args.repeats} repeats{f' (warm: {args.perturb} guesses moved by {PERTURBATION:g})' if args.perturb else ''}, "
        f"unloading pose moved {args.move_unloading:g} m in x; warm after the truck moved "
        f"0.5 m {', '.join(moves)}"
    )
    head = (
        f"{'site':<8} {'half':<14} {'free s':>7} {'it':>4} {'T s':>6} {'search s':>9} {'T s':>6} "
        f"{'ratio':>6} {'move':>4} {'warm s':>7} {'it':>4} {'T s':>6} {'guess s':>8}"
    )
    print(head)
    for site in args.sites:
        s = load_scenario(resolve_scenario(site))
        up = list(s.unloading_pose)
        up[0] += args.move_unloading
        s = replace(s, unloading_pose=up)
        truck = site_truck_pose(s)
        p, Ts = s.vehicle, s.planner.Ts
        for h, name in enumerate(HALF_NAMES):
            ends = [(s.loading_pose, s.unloading_pose), (s.unloading_pose, s.loading_pose)][h]
            common = dict(outline_safety_distance=s.outline_safety_distance)
            guess_times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                if cfg.first_guess == "search":
                    search_guess(*ends, p, s.rectangles(), outline_safety_distance=s.outline_safety_distance, name=name)
                else:
                    cold_guess(*map(np.asarray, ends), cfg.free_knots, p, s.rectangles(), 1.0, cfg.guess)
                guess_times.append(time.perf_counter() - t0)
            plain = (s.planner.N, Ts, p, s.rectangles(), s.safety_distance, cfg)
            runs = [_timed(plan_half, name, *ends, *plain, **common) for _ in range(args.repeats)]
            ok = [r for r in runs if r[0] is not None]
            search, t_search, why = (None, float("nan"), "")
            if not args.no_reference:
                search, t_search, why = _timed(
                    plan_half_shortest,
                    name,
                    *ends,
                    Ts,
                    p,
                    s.rectangles(),
                    s.safety_distance,
                    fixed,
                    n_max=2 * s.planner.N,
                    **common,
                )
            free_s = np.median([r[1] for r in ok]) if ok else float("nan")
            T_free = ok[0][0].N * Ts if ok else float("nan")
            T_search = search.half.N * Ts if search else float("nan")
            warm_all, fails = [], [("free", runs), ("search", [(search, t_search, why)] if why else [])]
            for k, move in enumerate(moves):
                dx, dy = MOVES[move]
                moved = place_truck(s, TruckPose(truck.x + dx, truck.y + dy, truck.yaw))
                ends_moved = [(moved.loading_pose, moved.unloading_pose), (moved.unloading_pose, moved.loading_pose)][h]
                after = (s.planner.N, Ts, p, moved.rectangles(), s.safety_distance, cfg)
                if args.perturb and ok and ok[0][0].program_knots is not None:
                    starts = [_perturbed(ok[0][0], seed) for seed in range(args.perturb)]
                else:
                    starts = [ok[0][0]] * args.repeats if ok else []
                warm = [_timed(plan_half, name, *ends_moved, *after, warm=w, **common) for w in starts]
                warm_ok = [r for r in warm if r[0] is not None]
                its = [r[0].iterations for r in warm_ok if isinstance(r[0].iterations, int)]
                warm_all += [r[1] for r in warm_ok]
                fails.append((f"warm {move}", warm))
                lead = (
                    f"{site:<8} {name:<14} {free_s:7.2f} {ok[0][0].iterations if ok else '-':>4} {T_free:6.2f} "
                    f"{t_search:9.2f} {T_search:6.2f} {t_search / free_s:6.1f}"
                    if k == 0
                    else " " * 61
                )
                print(
                    f"{lead} {move:>4} "
                    f"{np.median([r[1] for r in warm_ok]) if warm_ok else float('nan'):7.2f} "
                    f"{(f'{np.median(its):g}' if args.perturb else its[0]) if its else '-':>4} "
                    f"{warm_ok[0][0].N * Ts if warm_ok else float('nan'):6.2f}"
                    + (f" {np.median(guess_times):8.3f}" if k == 0 else "")
                    + (
                        f"  it {min(its)}-{max(its)}, T {_spread([r[0].N * Ts for r in warm_ok])}"
                        if args.perturb and its
                        else ""
                    )
                )
            if len(moves) > 1:
                print(
                    f"{'':<61} {'all':>4} {np.median(warm_all) if warm_all else float('nan'):7.2f}  (median of every warm start)"
                )
            for label, runs_ in fails:
                for r in runs_:
                    if r[0] is None:
                        print(f"    {label} failed after {r[1]:.1f} s: {r[2][:240]}")
                        break
    return 0


if __name__ == "__main__":
    sys.exit(main())
