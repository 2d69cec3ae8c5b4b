"""Command line of wl_drake: ``wl-drake <command> [options]`` (or ``python -m wl_drake``).

Commands
--------
validate   load and check a scenario file and print a summary of the site
plan       plan the loading cycle (NL-MPC + IPOPT): plan.json, plan.png
run        plan (or load a plan) and track the cycle with one controller
compare    all three trackers on one plan: Table 3 and the paper's Fig. 5-7
diagram    export the loading-cycle diagram as Graphviz (.dot, .svg)
plot       redraw the figures of a saved run
burden     per-step cost of each tracker vs the horizon (the paper's Fig. 8)
sweep      Monte Carlo sweep: random offsets, payload, lags, seeds; sweep.csv, summary.json

Adding a command: write ``_add_<command>(subparsers)`` that creates its parser from the shared
options of :mod:`wl_drake.cli.options` (``add_scenario_arg``, ``add_loop_args``, ...) and sets
``handler=`` to a function ``_cmd_<command>(args) -> int``, then call it from
:func:`build_parser`. Handlers stay thin: they parse arguments and call library functions. Bad
input raises :class:`~wl_drake.errors.UserError` (a :class:`~wl_drake.site.ScenarioError` is
one); :func:`main` prints it as one line ``wl-drake: error: <message>`` on stderr and returns the
error's exit code (2 for bad input, 3 when planning fails, 5 when the simulation cannot be
carried to its end), no traceback.
"""

import argparse
import os
import sys

from wl_drake.analysis import (
    burden,
    burden_table,
    compare,
    export_diagram,
    get_plan,
    load_plan_for,
    output_dir,
    redraw,
    run_cycle,
    run_ok,
    run_sweep,
    save_plan_outputs,
    summary_table,
    table3,
    write_run,
)
from wl_drake.cli.options import (
    add_controller_arg,
    add_controllers_arg,
    add_fault_args,
    add_loop_args,
    add_mpc_args,
    add_out_arg,
    add_plan_arg,
    add_plant_arg,
    add_quiet_arg,
    add_scenario_arg,
    add_view_args,
    nonneg_int,
    positive_int,
    scenario_from_args,
    settings_from_args,
)
from wl_drake.control import controller_label
from wl_drake.errors import PlanningError, SimulationError, UserError
from wl_drake.planning import PlannerOptions
from wl_drake.site import (
    describe_scenario,
    load_scenario,
    resolve_scenario,
    shipped_scenarios,
)
from wl_drake.version import __version__
from wl_drake.viz import record_cycle_html, serve_replay

PROG = "wl-drake"


def _cmd_validate(args: argparse.Namespace) -> int:
    path = resolve_scenario(args.scenario)
    scenario = load_scenario(path)
    print(f"file:            {path}")
    print(describe_scenario(scenario))
    print("OK: scenario is valid")
    return 0


def _add_validate(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check a scenario file and print a summary of the site",
        description="Load a scenario file, check every field and the poses' clearances, print a summary.",
    )
    add_scenario_arg(parser)
    parser.set_defaults(handler=_cmd_validate)


def _cmd_plan(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    out = output_dir(args.out)
    options = PlannerOptions(solver=args.planner_solver, max_iterations=args.max_iterations,
                             articulation_margin=args.articulation_margin)
    try:
        options.validate_for(scenario)
    except ValueError as e:
        raise UserError(f"--articulation-margin: {str(e).removeprefix('articulation_margin: ')}") from None
    plan = get_plan(scenario, options=options, quiet=args.quiet)
    save_plan_outputs(scenario, plan, out)
    for h in plan.halves:
        print(f"{h.name}: {h.status}, {h.iterations} iterations, {h.solve_time_s:.2f} s, cost {h.cost:.2f}, "
              f"min clearance {h.min_clearance_m:.3f} m (footprint {h.min_footprint_clearance_m:.3f} m)")
    print(f"wrote {out / 'plan.json'} and {out / 'plan.png'}")
    return 0


def _add_plan(subparsers) -> None:
    parser = subparsers.add_parser("plan", help="plan the loading cycle", description=(
        "Plan both halves of the loading cycle with the NL-MPC planner (IPOPT)."))
    add_scenario_arg(parser)
    add_out_arg(parser)
    parser.add_argument("--planner-solver", choices=("ipopt", "snopt"), default="ipopt", help="NLP solver (default: ipopt)")
    parser.add_argument("--max-iterations", type=positive_int, default=3000,
                        help="solver iteration limit per half; a plan not found within it exits 3 (default: 3000)")
    parser.add_argument("--articulation-margin", type=float, default=0.0, metavar="RAD",
                        help="plan with |gamma| <= gamma_max - RAD, leaving the trackers articulation for feedback "
                             "(default: 0, the paper's planner; docs/results.md measures 0.03)")
    add_quiet_arg(parser)
    parser.set_defaults(handler=_cmd_plan)


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = output_dir(args.out)
    plan = get_plan(scenario, args.plan, quiet=args.quiet)
    result, metrics = run_cycle(scenario, plan, controller=args.controller, plant=args.plant,
                                settings=settings, quiet=args.quiet)
    write_run(out, scenario, plan, result, metrics, settings)
    print(f"{controller_label(args.controller)} on the {args.plant} plant: "
          f"mean |e| = {metrics['mean_abs_tracking_error_m']:.3f} m, "
          f"max {metrics['max_tracking_error_m']:.3f} m, solver failures {metrics['solver_failures']}, "
          f"collisions {metrics['collisions']}, wall time {metrics['wall_time_s']:.2f} s")
    print(f"wrote {out}/metrics.json, log.csv and figures")
    _view(args, scenario, plan, {args.controller: result})
    if not run_ok(metrics):
        why = "diverged" if metrics["diverged"] else "collided"
        _error(f"the run {why} (max tracking error {metrics['max_tracking_error_m']:.2f} m, "
               f"{metrics['collisions']} samples in collision); its files are written")
        return 4
    return 0


def _add_run(subparsers) -> None:
    parser = subparsers.add_parser("run", help="track the loading cycle with one controller",
                                   description="Plan (or load a plan) and run the closed-loop loading cycle.")
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_controller_arg(parser, help="tracker (default: lpv)")
    add_out_arg(parser)
    add_loop_args(parser)
    add_view_args(parser)
    parser.set_defaults(handler=_cmd_run)


def _view(args: argparse.Namespace, scenario, plan, results) -> None:
    """``--html`` and ``--meshcat`` of run and compare: replay the logged runs."""
    if args.html:
        try:
            path = record_cycle_html(scenario, plan, results, args.html)
        except OSError as e:
            raise UserError(f"--html {args.html}: cannot write there ({e.strerror or e})") from None
        print(f"wrote {path} (Meshcat recording of the cycle; open it in a browser)")
    if args.meshcat:
        serve_replay(scenario, plan, results)


def _cmd_compare(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = output_dir(args.out)
    plan = get_plan(scenario, args.plan, quiet=args.quiet)
    doc, runs = compare(scenario, plan, plant=args.plant, settings=settings, seeds=args.seeds, out=out,
                        quiet=args.quiet)
    print(table3(doc))
    print(f"wrote {out}/comparison.json and fig5_tracking.png, fig6_angles.png, fig7_lpv_commands.png")
    _view(args, scenario, plan, runs)  # the ghosts: each tracker's run of the first seed
    bad = [c for c, m in doc["results"].items() if not run_ok(m)]
    if bad:
        # A baseline that fails is a result of the comparison, not a failure of the command.
        msg = (f"{', '.join(controller_label(c) for c in bad)} diverged or collided "
               f"(see metrics 'diverged' and 'collisions' in comparison.json)")
        if args.strict:
            _error(msg)
            return 4
        print(f"{PROG}: warning: {msg}", file=sys.stderr)
    return 0


def _add_compare(subparsers) -> None:
    parser = subparsers.add_parser("compare", help="compare NL-, LPV- and LTI-MPC on one plan (Table 3)",
                                   description="Run all three trackers on one plan; print Table 3 beside the paper's.")
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_out_arg(parser)
    parser.add_argument("--seeds", type=positive_int, default=1, help="disturbance seeds per controller (default: 1)")
    parser.add_argument("--strict", action="store_true",
                        help="exit 4 when any tracker's run diverged or collided (default: a warning)")
    add_loop_args(parser, plant_default="highfidelity")
    add_view_args(parser)
    parser.set_defaults(handler=_cmd_compare)


def _cmd_diagram(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = output_dir(args.out)
    plan = get_plan(scenario, args.plan, quiet=args.quiet)
    for p in export_diagram(scenario, plan, controller=args.controller, plant=args.plant, settings=settings, out=out):
        print(f"wrote {p}")
    return 0


def _add_diagram(subparsers) -> None:
    parser = subparsers.add_parser("diagram", help="export the diagram as Graphviz",
                                   description="Write the loading-cycle diagram as .dot (and .svg with Graphviz).")
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_controller_arg(parser)
    add_out_arg(parser, help=None)
    add_loop_args(parser)
    parser.set_defaults(handler=_cmd_diagram)


def _cmd_plot(args: argparse.Namespace) -> int:
    def scenario_for(metrics):
        if args.scenario is not None:
            return scenario_from_args(args)
        shipped = shipped_scenarios()
        if metrics.get("scenario") in shipped:
            return load_scenario(shipped[metrics["scenario"]])
        raise UserError(f"run used scenario '{metrics.get('scenario')}', which is not shipped: pass --scenario FILE")

    for p in redraw(args.run_dir, scenario_for):
        print(f"wrote {p}")
    return 0


def _add_plot(subparsers) -> None:
    parser = subparsers.add_parser("plot", help="redraw the figures of a saved run",
                                   description="Redraw the figures of a run directory without simulating.")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    add_scenario_arg(parser)
    parser.set_defaults(handler=_cmd_plot)


def _cmd_burden(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = output_dir(args.out)
    plan = get_plan(scenario, args.plan, quiet=args.quiet)
    doc = burden(scenario, plan, plant=args.plant, settings=settings, horizons=args.horizons,
                 controllers=args.controllers, out=out, quiet=args.quiet, repeats=args.repeats)
    print(burden_table(doc))
    print(f"wrote {out}/burden.json and burden.png")
    return 0


def _add_burden(subparsers) -> None:
    parser = subparsers.add_parser("burden", help="per-step cost of each tracker vs the horizon (Fig. 8)",
                                   description="Closed loop for each tracker and horizon on one plan; "
                                               "per-step time of the tracker update (median, p5, p95, max).")
    add_scenario_arg(parser)
    add_plan_arg(parser)
    parser.add_argument("--horizons", type=positive_int, nargs="+", default=[5, 10, 15, 20, 30, 40])
    add_controllers_arg(parser)
    parser.add_argument("--repeats", type=positive_int, default=1,
                        help="cycles per tracker and horizon, interleaved, step times pooled (default: 1)")
    add_out_arg(parser, help=None)
    add_loop_args(parser)
    parser.set_defaults(handler=_cmd_burden)


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.scheduler and args.workers is not None:
        raise UserError("--workers sizes the local cluster; it cannot be combined with --scheduler")
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = output_dir(args.out)
    plan = load_plan_for(scenario, args.plan, out, args.resume, quiet=args.quiet)
    doc = run_sweep(scenario, plan, out=out, n=args.n, controllers=args.controllers, plant=args.plant,
                    settings=settings, seed=args.sweep_seed, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, quiet=args.quiet)
    print(summary_table(doc))
    print(f"wrote {out}/sweep.csv, summary.json and sweep.png")
    return 0


def _add_sweep(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep", help="Monte Carlo sweep over random offsets, payload, actuator lags and seeds",
        description="Run each controller on n random draws (lateral offset +-1 m, heading +-0.1 rad, payload "
                    "+-30 %, actuator lags +-50 %, disturbance seed), in parallel with dask.distributed; "
                    "writes sweep.csv (row by row), summary.json and sweep.png.")
    add_scenario_arg(parser)
    add_plan_arg(parser)
    parser.add_argument("--n", type=positive_int, default=500, help="runs per controller (default: 500)")
    add_controllers_arg(parser, help="trackers to sweep (default: all)")
    add_plant_arg(parser, default="highfidelity")
    # The draws' seed, not the closed loop's: each run's disturbance seed is one of the draws.
    parser.add_argument("--seed", dest="sweep_seed", type=nonneg_int, default=0,
                        help="seed of the random draws (default: 0)")
    parser.add_argument("--workers", type=nonneg_int, default=None,
                        help="worker processes of the local Dask cluster (default: one per core; 0: serial)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                        help="use this existing Dask scheduler instead of a local cluster")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep in --out, skipping the runs already in sweep.csv")
    add_out_arg(parser)
    add_mpc_args(parser)
    add_fault_args(parser)
    add_quiet_arg(parser)
    parser.set_defaults(handler=_cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Plan and track the Y-shaped loading cycle of an articulated wheel loader (wl_drake).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_validate(subparsers)
    _add_plan(subparsers)
    _add_run(subparsers)
    _add_compare(subparsers)
    _add_diagram(subparsers)
    _add_plot(subparsers)
    _add_burden(subparsers)
    _add_sweep(subparsers)
    return parser


def _error(message: str) -> None:
    # One line whatever the message holds, so scripts can grep it.
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (UserError, PlanningError, SimulationError) as e:
        _error(str(e))
        return int(getattr(e, "exit_code", 2))
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except BrokenPipeError:
        # stdout closed early (`wl-drake ... | head`): not an error of ours; silence the
        # interpreter's own report at exit by pointing stdout at devnull.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
