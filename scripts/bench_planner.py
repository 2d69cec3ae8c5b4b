"""Benchmark the loading-cycle planner: median time per half, IPOPT iterations, final cost.

Prints figures (no pass/fail); reference on this machine class: CasADi + IPOPT with exact
Hessians takes 0.33 s (32 iterations, cost 99.75) and 0.85 s (72 iterations, cost 100.72).
"""

import argparse
import sys

import numpy as np

from wl_drake.planning import HALF_NAMES, PlannerOptions, plan_half
from wl_drake.site import load_scenario, resolve_scenario

CASADI_EXACT_HESSIAN = {"pile_to_truck": (0.33, 32, 99.75), "truck_to_pile": (0.85, 72, 100.72)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=None, help="scenario file or shipped name (default: default)")
    parser.add_argument("--repeats", type=int, default=3, help="solves per half (default: 3)")
    parser.add_argument("--solver", choices=("ipopt", "snopt"), default="ipopt")
    parser.add_argument(
        "--ablation", action="store_true", help="also time each tuned choice switched off, one at a time (IPOPT only)"
    )
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
