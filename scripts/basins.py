"""Which local optimum a free-time half lands in, by its start (docs/planner.md, "Basins"; issue 26).

For one half of a site: the free-time solve from the search's first guess, from the local guess, from
the shortest-half search's own half (warm), and from the search's guess under variants of its settings
and of the time weight; then cold solves after small truck moves. Prints the duration and where the
cusp is for each. Figures, no pass/fail::

    python scripts/basins.py --scenario quarry --half 0
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from wl_drake.planning import HALF_NAMES, PlannerOptions, plan_half
from wl_drake.planning.shortest import plan_half_shortest
from wl_drake.site import load_scenario, resolve_scenario
from wl_drake.site.truck import TruckPose, place_truck, site_truck_pose

SEARCH_VARIANTS = {
    "cusp_penalty 0": dict(cusp_penalty=0.0),
    "cusp_penalty 8": dict(cusp_penalty=8.0),
    "rest_penalty 0": dict(rest_penalty=0.0),
    "primitive_length 1": dict(primitive_length=1.0),
    "primitive_length 2": dict(primitive_length=2.0),
    "xy_resolution 0.25": dict(xy_resolution=0.25),
    "heading_resolution 10": dict(heading_resolution_deg=10.0),
    "tree_weight 1": dict(tree_weight=1.0),
    "blend_length 1": dict(blend_length=1.0),
    "blend_length 5": dict(blend_length=5.0),
}
TIME_WEIGHTS = (1000.0, 3000.0, 10000.0)
TRUCK_MOVES = (-0.5, 0.1, 0.25, 0.5)


def _cusp(half) -> str:
    v = half.u[:, 0]
    moving = np.flatnonzero(np.abs(v) > 1e-6)
    flips = np.flatnonzero(np.sign(v[moving])[1:] != np.sign(v[moving])[:-1])
    if not len(flips):
        return "no cusp"
    x = half.x[moving[flips[0] + 1]]
    return f"cusp at ({x[0]:.1f}, {x[1]:.1f})"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="quarry")
    parser.add_argument("--half", type=int, choices=(0, 1), default=0)
    args = parser.parse_args(argv)
    s = load_scenario(resolve_scenario(args.scenario))
    name = HALF_NAMES[args.half]

    def ends(site):
        return [(site.loading_pose, site.unloading_pose), (site.unloading_pose, site.loading_pose)][args.half]

    def free(cfg, site=s, **kw):
        planned = plan_half(
            name,
            *ends(site),
            site.planner.N,
            site.planner.Ts,
            site.vehicle,
            site.rectangles(),
            site.safety_distance,
            cfg,
            outline_safety_distance=site.outline_safety_distance,
            **kw,
        )
        return f"T {planned.N * site.planner.Ts:5.1f} s, {_cusp(planned)}"

    base = PlannerOptions(timing="free")
    print(f"{args.scenario}, {name}, free-time (SNOPT), the outline:")
    print(f"  search guess            {free(base)}")
    print(f"  local guess             {free(replace(base, first_guess='local'))}")
    shortest = plan_half_shortest(
        name,
        *ends(s),
        s.planner.Ts,
        s.vehicle,
        s.rectangles(),
        s.safety_distance,
        PlannerOptions(collision_model="outline"),
        n_max=2 * s.planner.N,
        outline_safety_distance=s.outline_safety_distance,
    ).half
    print(f"  the shortest search     T {shortest.N * s.planner.Ts:5.1f} s, {_cusp(shortest)} (fixed N, IPOPT)")
    print(f"  warm from it            {free(base, warm=shortest)}")
    for label, change in SEARCH_VARIANTS.items():
        print(f"  search {label:<17} {free(replace(base, search=replace(base.search, **change)))}")
    for w in TIME_WEIGHTS:
        print(f"  time_weight {w:<12g} {free(replace(base, time_weight=w))}")
    truck = site_truck_pose(s)
    for dy in TRUCK_MOVES:
        moved = place_truck(s, TruckPose(truck.x, truck.y + dy, truck.yaw))
        print(f"  truck moved {dy:+.2f} m in y {free(base, site=moved)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
