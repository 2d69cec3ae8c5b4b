"""Where the truck can stand (docs/operation.md, issue 26): a grid of truck placements, each planned from the
nominal loading pose by the shift's planners, the shortest-half search (``--timing fixed``) and the
free-time planner (``--timing free``), with the collision model of the shift.

Prints one line per placement and a summary: placements each planned, those only the free-time planner
planned, those only the search planned. ``--shift-chain``: each placement planned as ``operate`` plans a
cycle (:func:`~wl_drake.planning.shift_ahead.plan_requested_cycle`: the planner, then the longest fixed
halves before a cycle is skipped), its row saying which try planned it. Figures, no pass/fail::

    python scripts/reachability.py --scenario default --dx -4.5 -3 -1.5 0 --dy 0 2 4 6 \\
        --yaw -0.5 -0.25 0 0.25 0.5 --workers 2 --out docs/results/reachability/default.jsonl
"""

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from wl_drake.planning import PlannerOptions
from wl_drake.planning.shift_ahead import CycleRequest, plan_requested_cycle
from wl_drake.planning.shift_cycle import plan_shift_cycle
from wl_drake.planning.shift_settings import ShiftSettings
from wl_drake.site import load_scenario, resolve_scenario
from wl_drake.site.truck import TruckPose, site_truck_pose


def _plan(task):
    """(placement, timing) -> its row: planned or why not, the halves' knots, wall time."""
    scenario_name, model, (dx, dy, d), timing, chain = task
    s = load_scenario(resolve_scenario(scenario_name))
    truck = site_truck_pose(s)
    pose = TruckPose(truck.x + dx, truck.y + dy, truck.yaw + d)
    cfg = PlannerOptions(collision_model=model, timing=timing)
    t0 = time.perf_counter()
    tries = 1
    if chain:
        request = CycleRequest(0, pose, tuple(s.loading_pose), 0.0, None, measured=False)
        planned = plan_requested_cycle(s, request, cfg=cfg, settings=ShiftSettings())
        cycle, tries = planned.planning, planned.tries
    else:
        cycle = plan_shift_cycle(s, pose, np.asarray(s.loading_pose, float), 0.0, cfg=cfg, settings=ShiftSettings())
    return {
        "tries": tries,
        "dx": dx,
        "dy": dy,
        "yaw": d,
        "timing": timing,
        "planned": cycle.plan is not None,
        "knots": list(cycle.knots),
        "reason": cycle.reason[:300],
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="default")
    parser.add_argument("--collision-model", choices=("outline", "points"), default="outline")
    parser.add_argument("--dx", type=float, nargs="+", default=[-3.0, -1.5, 0.0], help="truck offsets in x (m)")
    parser.add_argument("--dy", type=float, nargs="+", default=[0.0, 2.0, 4.0], help="truck offsets in y (m)")
    parser.add_argument("--yaw", type=float, nargs="+", default=[-0.5, 0.0, 0.5], help="truck yaw offsets (rad)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="also write the rows as JSON lines here")
    parser.add_argument(
        "--search-rows",
        default=None,
        metavar="FILE",
        help="take the search's rows from this earlier --out (the search is the free-time planner's "
        "reference and slow: 1-4 min a placement) and plan the free-time ones only",
    )
    parser.add_argument(
        "--shift-chain",
        action="store_true",
        help="plan each placement as operate does: the planner, then the longest fixed halves (its rows' 'tries')",
    )
    args = parser.parse_args(argv)
    placements = list(itertools.product(args.dx, args.dy, args.yaw))
    rows = {}
    timings = ("free", "fixed")
    if args.search_rows:
        with open(args.search_rows) as f:
            for line in f:
                row = json.loads(line)
                if row["timing"] == "fixed" and (row["dx"], row["dy"], row["yaw"]) in placements:
                    rows[(row["dx"], row["dy"], row["yaw"], "fixed")] = row
        missing = [pl for pl in placements if (*pl, "fixed") not in rows]
        if missing:
            print(f"reachability: {args.search_rows} has no search row for {missing}", file=sys.stderr)
            return 2
        timings = ("free",)
    tasks = [(args.scenario, args.collision_model, pl, t, args.shift_chain) for pl in placements for t in timings]
    print(
        f"{args.scenario}, {args.collision_model}: {len(placements)} placements x {len(timings)} planners, "
        f"{args.workers} workers" + (f" (the search's rows from {args.search_rows})" if args.search_rows else "")
    )
    out = open(args.out, "w") if args.out else None  # noqa: SIM115 - closed below
    with ProcessPoolExecutor(args.workers) as pool:
        for row in pool.map(_plan, tasks):
            rows[(row["dx"], row["dy"], row["yaw"], row["timing"])] = row
            status = f"plans (N {row['knots'][0]}+{row['knots'][1]})" if row["planned"] else "fails"
            status += f", try {row['tries']}" if args.shift_chain else ""
            print(
                f"dx {row['dx']:+5.1f} dy {row['dy']:+5.1f} yaw {row['yaw']:+5.2f} {row['timing']:<5} {status:<18} "
                f"{row['wall_s']:6.1f} s  {'' if row['planned'] else row['reason'][:120]}",
                flush=True,
            )
            if out:
                out.write(json.dumps(row) + "\n")
    if out:
        out.close()
    free = {pl for pl in placements if rows[(*pl, "free")]["planned"]}
    search = {pl for pl in placements if rows[(*pl, "fixed")]["planned"]}
    wall = {t: np.median([r["wall_s"] for k, r in rows.items() if k[3] == t]) for t in ("free", "fixed")}
    print(
        f"planned: free-time {len(free)}, search {len(search)} of {len(placements)}; "
        f"newly planned by the free-time planner {len(free - search)}, planned by the search only "
        f"{len(search - free)} {sorted(search - free)}; median wall per placement: free {wall['free']:.1f} s, "
        f"search {wall['fixed']:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
