"""``wl-drake operate``: a working shift of many loading cycles, the truck placed anew each cycle."""

from __future__ import annotations

import argparse
import math
from wl_drake.analysis import OutputDir, check_file_target, say, staged_file
from wl_drake.analysis.shift import (
    SHIFT_EXTRA_KNOTS,
    SHIFT_KIND,
    ShiftJob,
    ShiftSettings,
    check_shift_folder,
    no_cycle_ran,
    run_shift,
)
from wl_drake.analysis.shift.figure import shift_figure, shift_html
from wl_drake.cli.commands import error
from wl_drake.cli.options import (
    add_controller_arg,
    add_mpc_args,
    add_plant_arg,
    add_quiet_arg,
    add_scenario_arg,
    finite_float,
    int_in,
    nonneg_int,
    positive_int,
    scenario_from_args,
    settings_from_args,
)
from wl_drake.errors import PlanningError, UserError
from wl_drake.planning import PlannerOptions
from wl_drake.site.scenario import TruckPlacement
from wl_drake.site.truck import draw_truck_poses, load_truck_poses, site_truck_pose

MAX_CYCLES = 10_000
"""The most cycles one shift runs (a typo guard: a 200-cycle shift takes about two hours here)."""


def add_operate(subparsers) -> None:
    parser = subparsers.add_parser(
        "operate", help="a working shift: many loading cycles in a row, the truck placed anew each cycle",
        description="Run K loading cycles in one diagram and one Simulator: each cycle is planned from the "
                    "machine's measured pose to this cycle's truck and back to the pile, the halves as short as "
                    "they plan; replanning 'deviation' and the supervisor on. Writes cycles.csv (row by row), "
                    "paths.csv, shift.json, shift.png and shift_state.pkl (for --resume), and manifest.json (the "
                    "folder is one set: complete when the shift ends). A shift in which no cycle ran (every truck "
                    "pose skipped) exits 3.")
    add_scenario_arg(parser)
    parser.add_argument("--cycles", type=int_in(1, MAX_CYCLES), required=True, help="loading cycles to run")
    add_controller_arg(parser, help="tracker (default: lpv)")
    add_plant_arg(parser, default="highfidelity")
    parser.add_argument("--truck-region", type=finite_float, nargs=4, metavar=("X0", "X1", "Y0", "Y1"), default=None,
                        help="box the truck's centre is drawn in, uniformly, per cycle (default: the site file's "
                             "truck_placement)")
    parser.add_argument("--truck-yaw-range", type=finite_float, default=None, metavar="RAD",
                        help="half-width of the truck's yaw draw about its site-file yaw (default: the site file's)")
    parser.add_argument("--truck-poses", metavar="FILE", default=None,
                        help="one truck pose per cycle, {poses: [{x, y, yaw}, ...]} (instead of the draw)")
    parser.add_argument("--seed", type=nonneg_int, default=None,
                        help="seed of the truck draws and of the plant's disturbances (default: 0)")
    parser.add_argument("--lateral-offset", type=finite_float, default=None, metavar="M",
                        help="the first cycle's start, left of the loading pose (default: 0 m)")
    parser.add_argument("--replan", choices=("never", "deviation", "cusp"), default=None,
                        help="replanning within a cycle (default: deviation)")
    parser.add_argument("--supervisor", choices=("on", "off"), default=None, help="the safety supervisor (default: on)")
    parser.add_argument("--max-iterations", type=positive_int, default=None,
                        help=f"IPOPT's limit per try of the shortest-half search (default: "
                             f"{ShiftSettings().search_iterations})")
    parser.add_argument("--speed-margin", type=finite_float, default=None, metavar="F",
                        help="fraction of the top speed and speed rate held back when planning each cycle, in "
                             f"[0, 0.5] (default: {ShiftSettings().speed_margin:g}; 0 plans at the limits; the "
                             "trackers keep them)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the shift in --out from its last finished cycle (same options)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    parser.add_argument("--html", metavar="FILE", default=None,
                        help="also save the whole shift as a self-contained Meshcat HTML recording (the trucks "
                             "where they stood, the loader driving every cycle)")
    add_mpc_args(parser)
    add_quiet_arg(parser)
    parser.set_defaults(handler=cmd_operate, inject_solver_failure_rate=None, sensor_dropout_rate=None)


def _trucks(args, scenario) -> list:
    try:
        site_truck_pose(scenario)
    except ValueError as e:
        raise UserError(f"{e}: a shift places the truck anew each cycle") from None
    if args.truck_poses:
        if args.truck_region or args.truck_yaw_range is not None:
            raise UserError("--truck-poses gives every pose: it cannot be combined with --truck-region or "
                            "--truck-yaw-range")
        poses = load_truck_poses(args.truck_poses)
        if len(poses) < args.cycles:
            raise UserError(f"--truck-poses {args.truck_poses}: {len(poses)} poses for --cycles {args.cycles}")
        return poses[:args.cycles]
    site = scenario.truck_placement
    placement = TruckPlacement(list(args.truck_region) if args.truck_region else list(site.region),
                               site.yaw_range if args.truck_yaw_range is None else args.truck_yaw_range)
    try:
        placement.validate()
    except ValueError as e:
        flag = "--truck-yaw-range" if str(e).startswith("yaw_range") else "--truck-region"
        raise UserError(f"{flag}: {e}") from None
    try:
        return draw_truck_poses(scenario, args.cycles, args.seed or 0, placement)
    except ValueError as e:  # no region given anywhere
        raise UserError(str(e)) from None


def cmd_operate(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    if args.lateral_offset is None:
        args.lateral_offset = 0.0
    if args.replan is None:
        args.replan = "deviation"
    settings = settings_from_args(args)
    if not settings.replan.extra_knots:  # a shift's replans may lengthen a half (docs/operation.md)
        settings.replan.extra_knots = list(SHIFT_EXTRA_KNOTS)
    trucks = _trucks(args, scenario)
    shift = ShiftSettings()
    if args.max_iterations is not None:
        shift.search_iterations = args.max_iterations
    if args.speed_margin is not None:
        shift.speed_margin = args.speed_margin
    try:
        shift.validate()
    except ValueError as e:
        flag = "--speed-margin" if str(e).startswith("speed_margin") else "--max-iterations"
        raise UserError(f"{flag}: {e}") from None
    output = OutputDir(args.out, command_line=getattr(args, "command_line", None), scenario=scenario,
                       kind=SHIFT_KIND)
    check_shift_folder(output.path, args.resume)
    if args.html:
        check_file_target(args.html, "--html")
    job = ShiftJob(scenario, trucks, args.controller, args.plant, settings, shift, PlannerOptions())
    with output:
        summary = run_shift(job, output, resume=args.resume, progress=None if args.quiet else say)
        shift_figure(output.path, scenario, into=output.staging)
    out = output.path
    print(shift_summary(summary))
    print(f"wrote {out}/{', '.join(n for n in output.files)} and manifest.json")
    if args.html:
        with staged_file(args.html, "--html") as tmp:  # whole or not at all, as run's and compare's
            shift_html(out, scenario, tmp)
        print(f"wrote {args.html}")
    if no_cycle_ran(summary):
        # The planner could plan none of the cycles: the shift's exit code is planning's (3).
        error("no cycle ran: every truck pose was skipped (cycles.csv says why); the shift's files are written")
        return PlanningError.exit_code
    return 0


def shift_summary(s: dict) -> str:
    """The shift in a few lines (stdout)."""
    per_tonne = s["traction_energy_per_tonne_kj"]
    lines = [
        f"cycles: {s['done']} done of {s['cycles']} ({s['skipped']} skipped, {s['skipped_confirmed_unreachable']} "
        f"confirmed unreachable; {s['safe_stopped']} safe-stopped, {s['diverged']} diverged, {s['collided']} collided)",
        f"productivity: {s['cycles_per_hour']:.1f} cycles/h, {s['tonnes_per_hour']:.0f} t/h over "
        f"{s['simulated_time_h'] * 60:.1f} min simulated; mean cycle {s['mean_cycle_time_s']:.1f} s",
        f"energy: traction {per_tonne:.1f} kJ/t, braking {s['braking_energy_per_tonne_kj']:.1f} kJ/t"
        if not math.isnan(per_tonne) else "energy: no payload moved",
        f"tracking: mean error {s['mean_tracking_error_m']:.3f} m, min clearance {s['min_clearance_m']:.2f} m, "
        f"{s['safe_stops']} safe stops, {s['replans']} replans ({s['replan_failures']} failed), "
        f"{s['direction_changes_per_cycle']:.1f} direction changes per cycle"
        if s["cycles"] > s["skipped"] else "tracking: no cycle ran (every truck pose was skipped: cycles.csv says why)",
    ]
    return "\n".join(lines)


__all__ = ["add_operate", "cmd_operate", "shift_summary"]
