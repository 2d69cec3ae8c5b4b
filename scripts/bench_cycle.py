"""Real-time factors of whole loading cycles (simulation alone, the plan loaded or planned once).

For each tracker and plant: wall time of `simulate_cycle` over the 40 s cycle and the
real-time factor (simulated seconds per wall second). Targets (LPV-MPC): >= 40x on the
kinematic plant, >= 20x on the high-fidelity plant, >= 5x on the multibody plant (its default
settings), all three in one run.
"""

import argparse
import sys

import numpy as np

from wl_drake.analysis import get_plan, run_cycle
from wl_drake.sim import CycleSettings
from wl_drake.site import load_scenario, resolve_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=None)
    parser.add_argument("--plan", default=None, help="saved plan.json (default: plan once)")
    parser.add_argument("--controllers", nargs="+", default=["lpv", "lti", "nl"])
    parser.add_argument("--plants", nargs="+", default=["kinematic", "highfidelity", "multibody"])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    scenario = load_scenario(resolve_scenario(args.scenario))
    plan = get_plan(scenario, args.plan, quiet=True)
    print(f"{'controller':<10} {'plant':<13} {'wall s (median)':>16} {'real-time factor':>17}")
    for plant in args.plants:
        for c in args.controllers:
            walls = []
            for _ in range(args.repeats):
                _, m = run_cycle(scenario, plan, controller=c, plant=plant, settings=CycleSettings(), quiet=True)
                walls.append(m["wall_time_s"])
            w = float(np.median(walls))
            print(f"{c:<10} {plant:<13} {w:16.3f} {m['sim_time_s'] / w:16.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
