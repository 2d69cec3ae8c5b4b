"""``wl-drake operate``: a working shift of many loading cycles, the truck placed anew each cycle.

Its options are in :mod:`wl_drake.cli.study_parsers` (``add_operate``), which imports this module only
when the command runs."""

from __future__ import annotations

import argparse
import math

from wl_drake.analysis import say
from wl_drake.analysis.shift import no_cycle_ran, run_shift
from wl_drake.analysis.shift.figure import shift_figure, shift_html
from wl_drake.cli.messages import error
from wl_drake.cli.options import scenario_from_args, settings_from_args
from wl_drake.errors import PlanningError, UserError
from wl_drake.planning import SHIFT_EXTRA_KNOTS, PlannerOptions, ShiftSettings
from wl_drake.sim.shift import SHIFT_COLLISION_MODEL, SHIFT_TIMING, ShiftJob
from wl_drake.site.scenario import TruckPlacement
from wl_drake.site.truck import draw_truck_poses, load_truck_poses, site_truck_pose
from wl_drake.store import SHIFT_KIND, OutputDir, check_file_target, check_shift_folder, staged_file


def _trucks(args, scenario) -> list:
    try:
        site_truck_pose(scenario)
    except ValueError as e:
        raise UserError(f"{e}: a shift places the truck anew each cycle") from None
    if args.truck_poses:
        if args.truck_region or args.truck_yaw_range is not None:
            raise UserError(
                "--truck-poses gives every pose: it cannot be combined with --truck-region or --truck-yaw-range"
            )
        poses = load_truck_poses(args.truck_poses)
        if len(poses) < args.cycles:
            raise UserError(f"--truck-poses {args.truck_poses}: {len(poses)} poses for --cycles {args.cycles}")
        return poses[: args.cycles]
    site = scenario.truck_placement
    placement = TruckPlacement(
        list(args.truck_region) if args.truck_region else list(site.region),
        site.yaw_range if args.truck_yaw_range is None else args.truck_yaw_range,
    )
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
    settings = settings_from_args(args, scenario)
    if not settings.replan.extra_knots:  # a shift's replans may lengthen a half (docs/operation.md)
        settings.replan.extra_knots = list(SHIFT_EXTRA_KNOTS)
    trucks = _trucks(args, scenario)
    shift = ShiftSettings()
    if args.max_iterations is not None:
        shift.search_iterations = args.max_iterations
    if args.speed_margin is not None:
        shift.speed_margin = args.speed_margin
    if args.plan_ahead is not None:
        shift.plan_ahead = args.plan_ahead == "on"
    if args.plan_latency is not None:
        shift.plan_latency_s = args.plan_latency
    if args.plan_starts is not None:
        shift.free_starts = tuple(args.plan_starts)
    try:
        shift.validate()
    except ValueError as e:
        flags = {"speed_margin": "--speed-margin", "plan_latency_s": "--plan-latency", "free_starts": "--plan-starts"}
        raise UserError(f"{flags.get(str(e).split(':')[0], '--max-iterations')}: {e}") from None
    output = OutputDir(args.out, command_line=getattr(args, "command_line", None), scenario=scenario, kind=SHIFT_KIND)
    check_shift_folder(output.path, args.resume)
    if args.html:
        check_file_target(args.html, "--html")
    # The free-time planner by default (issue 26): one solve per half, warm from the last cycle.
    given = {k: getattr(args, k) for k in ("collision_model", "timing") if getattr(args, k, None) is not None}
    planner = PlannerOptions(**{"collision_model": SHIFT_COLLISION_MODEL, "timing": SHIFT_TIMING, **given})
    if args.plan_starts is not None and planner.timing != "free":
        raise UserError(
            "--plan-starts: the starts are the free-time planner's; --timing fixed plans the shortest-half search"
        )
    job = ShiftJob(
        scenario, trucks, args.controller, args.plant, settings, shift, planner, plan_workers=args.plan_workers
    )
    with output:
        summary = run_shift(job, output, resume=args.resume, progress=None if args.quiet else say)
        shift_figure(output.path, scenario, into=output.staging, collision_model=planner.collision_model)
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
        f"{s['simulated_time_h'] * 60:.1f} min of cycles; {s['tonnes_per_working_hour']:.0f} t/h in a "
        f"{s['working_hour_min']:g}-minute working hour",
        f"cycle: mean {s['mean_cycle_time_s']:.1f} s = fill {s['mean_fill_s']:.1f} + haul {s['mean_haul_s']:.1f} "
        f"+ boom wait {s['mean_boom_wait_s']:.1f} + dump {s['mean_dump_s']:.1f} + return {s['mean_return_s']:.1f} "
        f"+ lower wait {s['mean_lower_wait_s']:.1f} s (lift {s['mean_lift_s']:.1f} s while hauling)"
        if s["cycles"] > s["skipped"]
        else "cycle: no cycle ran",
        f"energy: traction {per_tonne:.1f} kJ/t, braking {s['braking_energy_per_tonne_kj']:.1f} kJ/t, "
        f"lifting {s['lift_energy_per_tonne_kj']:.1f} kJ/t"
        if not math.isnan(per_tonne)
        else "energy: no payload moved",
        f"tracking: mean error {s['mean_tracking_error_m']:.3f} m, min clearance {s['min_clearance_m']:.2f} m (axle points), "
        f"frames {s['min_frame_clearance_m']:.2f} m (outline), "
        f"{s['safe_stops']} safe stops, {s['replans']} replans ({s['replan_failures']} failed), "
        f"{s['direction_changes_per_cycle']:.1f} direction changes per cycle"
        if s["cycles"] > s["skipped"]
        else "tracking: no cycle ran (every truck pose was skipped: cycles.csv says why)",
        f"planning: {s['mean_plan_wait_s']:.2f} s per cycle waited for plans (simulated), {s['plan_retried']} "
        f"cycles retried; wall time {s['planning_wall_s']:.0f} s planning, {s['plan_blocked_wall_s']:.0f} s of it "
        f"waited for",
    ]
    return "\n".join(lines)


__all__ = ["cmd_operate", "shift_summary"]
