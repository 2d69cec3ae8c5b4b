"""Benchmark replanning the rest of a half from perturbed states: warm-started against cold (issue 13).

For each site: plan the cycle once, then at ``--points`` knots along each half perturb the planned
state by a seeded uniform draw within +-``--lateral`` m across the heading and +-``--heading`` rad,
and replan the rest of the half from it, the plan's command at that knot in force, warm-started
from the plan (:func:`wl_drake.planning.replan_rest`) and cold (the planner's own initial guess):
the same problems, same run. Prints per site and mode the success count, the median, p95 and max
wall time (s) of a replan (every attempt, build and guess included), the median CPU time of this
process (s; what the wall time would be on an idle machine, the cores being shared), the median
IPOPT iterations of the successful attempt and how many replans lengthened the half. Figures, no
pass/fail; the issue's target is a warm median <= 0.3 s on the default and quarry sites.
"""

import argparse
import sys
import time

import numpy as np

from wl_drake.planning import PlannerOptions, plan_cycle, replan_rest
from wl_drake.site import load_scenario, resolve_scenario


def perturbed(x: np.ndarray, lateral: float, heading: float) -> np.ndarray:
    """``x`` moved ``lateral`` (m) to the left of its heading and turned by ``heading`` (rad)."""
    out = np.array(x, dtype=float)
    out[:2] += lateral * np.array([-np.sin(x[2]), np.cos(x[2])])
    out[2] += heading
    return out


def bench_site(
    name: str, points: int, seed: int, lateral: float, heading: float, verbose: bool, model: str = "outline"
) -> dict:
    """Replans per mode ('warm', 'cold'): (result, CPU time (s), lengthened) each, of a plan by ``model``
    (its replans keep it)."""
    scenario = load_scenario(resolve_scenario(name))
    plan = plan_cycle(scenario, PlannerOptions(collision_model=model))
    rng = np.random.default_rng(seed)
    rows = {"warm": [], "cold": []}
    for h, old in enumerate(plan.halves):
        for k in np.linspace(0, old.N - 1, points).round().astype(int):
            x = perturbed(old.x[k], rng.uniform(-lateral, lateral), rng.uniform(-heading, heading))
            for mode, out in rows.items():
                cpu = time.process_time()
                r = replan_rest(plan, h, int(k), x, old.u[k], scenario, warm=mode == "warm")
                out.append((r, time.process_time() - cpu, r.success and r.knots > old.N - k))
                if verbose:
                    print(
                        f"  {old.name} k={k:3d} {mode}: {'ok  ' if r.success else 'FAIL'} {r.wall_time_s:6.3f} s, "
                        f"{r.knots} knots, {r.attempts} solves, {r.iterations} it, recovery {r.recovery_knots}"
                        + ("" if r.success else f"  ({r.reason[:160]})")
                    )
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--scenario",
        nargs="+",
        default=["default", "quarry"],
        help="scenario files or shipped names (default: default quarry)",
    )
    parser.add_argument("--points", type=int, default=10, help="perturbed states per half (default: 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default: 0)")
    parser.add_argument("--lateral", type=float, default=0.5, help="lateral offset range +- (m, default: 0.5)")
    parser.add_argument("--heading", type=float, default=0.1, help="heading offset range +- (rad, default: 0.1)")
    parser.add_argument("--verbose", action="store_true", help="one line per replan")
    parser.add_argument(
        "--collision-model",
        choices=("outline", "points"),
        default="outline",
        help="what the plan keeps from the obstacles, and so its replans (default: outline, the planner's)",
    )
    args = parser.parse_args(argv)
    print(
        f"{'site':<10} {'mode':<5} {'ok':>6} {'median s':>9} {'p95 s':>7} {'max s':>7} {'cpu med s':>10} "
        f"{'median it':>10} {'lengthened':>10}"
    )
    for name in args.scenario:
        rows = bench_site(name, args.points, args.seed, args.lateral, args.heading, args.verbose, args.collision_model)
        for mode, out in rows.items():
            wall = np.array([r.wall_time_s for r, _, _ in out])
            cpu = np.array([c for _, c, _ in out])
            it = [r.iterations for r, _, _ in out if r.success]
            ok = sum(r.success for r, _, _ in out)
            print(
                f"{name:<10} {mode:<5} {ok:>3}/{len(out):<2} {np.median(wall):9.3f} {np.percentile(wall, 95):7.3f} "
                f"{wall.max():7.3f} {np.median(cpu):10.3f} {np.median(it) if it else float('nan'):10.0f} "
                f"{sum(longer for _, _, longer in out):>10}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
