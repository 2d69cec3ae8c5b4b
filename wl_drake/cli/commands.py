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

Adding a command: write ``_add_<command>(subparsers)`` that creates its parser (use
:func:`_add_scenario_arg` for ``--scenario``) and sets ``handler=`` to a function
``(args) -> int``, then call it from :func:`build_parser`. Handlers stay thin: they parse
arguments and call library functions. Bad input raises
:class:`~wl_drake.errors.UserError` (a :class:`~wl_drake.scenario.ScenarioError` is
one); :func:`main` prints it as one line ``wl-drake: error: <message>`` on stderr and
returns the error's exit code (2 for bad input, 3 when planning fails, 5 when the
simulation cannot be carried to its end), no traceback.
"""

import argparse
import sys

from wl_drake import __version__
from wl_drake.errors import PlanningError, SimulationError, UserError
from wl_drake.site.scenario import (
    Scenario,
    describe_scenario,
    load_scenario,
    resolve_scenario,
    shipped_scenarios,
)

PROG = "wl-drake"


def _add_scenario_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--scenario FILE`` (a path, or the name of a shipped scenario; default: the shipped default)."""
    names = ", ".join(shipped_scenarios())
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        default=None,
        help=f"scenario file (YAML or JSON) or name of a shipped one ({names}); default: default",
    )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load the scenario chosen by ``--scenario`` (see :func:`_add_scenario_arg`)."""
    return load_scenario(resolve_scenario(args.scenario))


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
    _add_scenario_arg(parser)
    parser.set_defaults(handler=_cmd_validate)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {v}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _probability(text: str) -> float:
    v = _finite_float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {v:g}")
    return v


def _finite_float(text: str) -> float:
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def _add_plan_arg(parser) -> None:
    parser.add_argument("--plan", metavar="FILE", default=None,
                        help="reuse a saved plan.json (from `wl-drake plan`) instead of planning again")


def _add_loop_args(parser, *, plant_default: str = "kinematic") -> None:
    from wl_drake.control import FORMULATIONS, SOLVERS
    from wl_drake.sim import PLANTS

    parser.add_argument("--plant", choices=PLANTS, default=plant_default, help=f"plant model (default: {plant_default})")
    parser.add_argument("--horizon", type=_positive_int, default=None, help="MPC horizon N (default: 10)")
    parser.add_argument("--solver", choices=SOLVERS, default=None, help="QP solver of LPV-/LTI-MPC (default: clarabel)")
    parser.add_argument("--formulation", choices=FORMULATIONS, default=None,
                        help="'physical' keeps the input-rate bounds (default), 'paper' drops them")
    parser.add_argument("--settings", metavar="FILE", default=None, help="YAML/JSON file of CycleSettings overrides")
    parser.add_argument("--lateral-offset", type=_finite_float, default=None, metavar="M",
                        help="initial lateral offset of the rear axle, + to the left (default: 0.5)")
    parser.add_argument("--seed", type=_nonneg_int, default=None, help="disturbance/noise/fault seed (default: 0)")
    parser.add_argument("--inject-solver-failure-rate", type=_probability, default=None, metavar="P",
                        help="treat each tracker solve as failed with probability P (fault injection)")
    parser.add_argument("--sensor-dropout-rate", type=_probability, default=None, metavar="P",
                        help="lose each measurement sample with probability P, holding the last (fault injection)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def settings_from_args(args):
    """CycleSettings from --settings, then the explicit flags on top."""
    from dataclasses import replace

    from wl_drake.sim import CycleSettings
    from wl_drake.site import load_dataclass

    s = load_dataclass(CycleSettings, args.settings) if getattr(args, "settings", None) else CycleSettings()
    mpc = s.mpc
    if getattr(args, "horizon", None) is not None:
        mpc = replace(mpc, horizon=args.horizon)
    if getattr(args, "solver", None) is not None:
        mpc = replace(mpc, solver=args.solver)
    if getattr(args, "formulation", None) is not None:
        mpc = replace(mpc, formulation=args.formulation)
    try:
        mpc.validate()
    except ValueError as e:
        raise UserError(f"settings: mpc.{e}") from None
    s = replace(s, mpc=mpc)
    if getattr(args, "lateral_offset", None) is not None:
        s = replace(s, lateral_offset=args.lateral_offset)
    if getattr(args, "seed", None) is not None:
        s = replace(s, seed=args.seed)
    if getattr(args, "inject_solver_failure_rate", None) is not None:
        s = replace(s, inject_solver_failure_rate=args.inject_solver_failure_rate)
    if getattr(args, "sensor_dropout_rate", None) is not None:
        s = replace(s, sensor_dropout_rate=args.sensor_dropout_rate)
    for name in ("inject_solver_failure_rate", "sensor_dropout_rate"):
        if not 0.0 <= getattr(s, name) <= 1.0:
            raise UserError(f"settings: {name}: must be a probability in [0, 1], got {getattr(s, name)}")
    if s.log_period <= 0.0:
        raise UserError(f"settings: log_period: must be > 0, got {s.log_period}")
    return s


def _cmd_plan(args) -> int:
    from wl_drake.analysis import jobs as ex
    from wl_drake.planning import PlannerOptions

    scenario = scenario_from_args(args)
    out = ex.output_dir(args.out)
    options = PlannerOptions(solver=args.planner_solver, max_iterations=args.max_iterations,
                             articulation_margin=args.articulation_margin)
    try:
        options.validate_for(scenario)
    except ValueError as e:
        raise UserError(f"--articulation-margin: {str(e).removeprefix('articulation_margin: ')}") from None
    plan = ex.get_plan(scenario, options=options, quiet=args.quiet)
    ex.save_plan_outputs(scenario, plan, out)
    for h in plan.halves:
        print(f"{h.name}: {h.status}, {h.iterations} iterations, {h.solve_time_s:.2f} s, cost {h.cost:.2f}, "
              f"min clearance {h.min_clearance_m:.3f} m (footprint {h.min_footprint_clearance_m:.3f} m)")
    print(f"wrote {out / 'plan.json'} and {out / 'plan.png'}")
    return 0


def _add_plan(subparsers) -> None:
    parser = subparsers.add_parser("plan", help="plan the loading cycle", description=_cmd_plan.__doc__ or
                                   "Plan both halves of the loading cycle with the NL-MPC planner (IPOPT).")
    _add_scenario_arg(parser)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--planner-solver", choices=("ipopt", "snopt"), default="ipopt", help="NLP solver (default: ipopt)")
    parser.add_argument("--max-iterations", type=_positive_int, default=3000,
                        help="solver iteration limit per half; a plan not found within it exits 3 (default: 3000)")
    parser.add_argument("--articulation-margin", type=float, default=0.0, metavar="RAD",
                        help="plan with |gamma| <= gamma_max - RAD, leaving the trackers articulation for feedback "
                             "(default: 0, the paper's planner; docs/results.md measures 0.03)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.set_defaults(handler=_cmd_plan)


def _cmd_run(args) -> int:
    from wl_drake.analysis import jobs as ex

    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = ex.output_dir(args.out)
    plan = ex.get_plan(scenario, args.plan, quiet=args.quiet)
    result, metrics = ex.run_cycle(scenario, plan, controller=args.controller, plant=args.plant,
                                   settings=settings, quiet=args.quiet)
    ex.write_run(out, scenario, plan, result, metrics, settings)
    print(f"{ex.LABELS[args.controller]} on the {args.plant} plant: mean |e| = {metrics['mean_abs_tracking_error_m']:.3f} m, "
          f"max {metrics['max_tracking_error_m']:.3f} m, solver failures {metrics['solver_failures']}, "
          f"collisions {metrics['collisions']}, wall time {metrics['wall_time_s']:.2f} s")
    print(f"wrote {out}/metrics.json, log.csv and figures")
    _view(args, scenario, plan, {args.controller: result})
    if not ex.run_ok(metrics):
        why = "diverged" if metrics["diverged"] else "collided"
        _error(f"the run {why} (max tracking error {metrics['max_tracking_error_m']:.2f} m, "
               f"{metrics['collisions']} samples in collision); its files are written")
        return 4
    return 0


def _add_run(subparsers) -> None:
    from wl_drake.control import CONTROLLERS

    parser = subparsers.add_parser("run", help="track the loading cycle with one controller",
                                   description="Plan (or load a plan) and run the closed-loop loading cycle.")
    _add_scenario_arg(parser)
    _add_plan_arg(parser)
    parser.add_argument("--controller", choices=CONTROLLERS, default="lpv", help="tracker (default: lpv)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _add_loop_args(parser)
    _add_view_args(parser)
    parser.set_defaults(handler=_cmd_run)


def _add_view_args(parser) -> None:
    parser.add_argument("--meshcat", action="store_true",
                        help="replay the cycle live in Meshcat after the run (prints the URL on stderr; "
                             "on a terminal, Enter starts the replay and Enter quits)")
    parser.add_argument("--html", metavar="FILE", default=None,
                        help="save the cycle as a self-contained Meshcat HTML recording that plays offline")


def _view(args, scenario, plan, results) -> None:
    """``--html`` and ``--meshcat`` of run and compare: replay the logged runs."""
    if not (args.html or args.meshcat):
        return
    from wl_drake.viz import meshcat as visualizer

    if args.html:
        try:
            path = visualizer.record_cycle_html(scenario, plan, results, args.html)
        except OSError as e:
            raise UserError(f"--html {args.html}: cannot write there ({e.strerror or e})") from None
        print(f"wrote {path} (Meshcat recording of the cycle; open it in a browser)")
    if args.meshcat:
        visualizer.serve_replay(scenario, plan, results)


def _cmd_compare(args) -> int:
    from wl_drake.analysis import jobs as ex

    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = ex.output_dir(args.out)
    plan = ex.get_plan(scenario, args.plan, quiet=args.quiet)
    doc, runs = ex.compare(scenario, plan, plant=args.plant, settings=settings, seeds=args.seeds, out=out,
                           quiet=args.quiet)
    print(ex.table3(doc))
    print(f"wrote {out}/comparison.json and fig5_tracking.png, fig6_angles.png, fig7_lpv_commands.png")
    if args.html or args.meshcat:
        _view(args, scenario, plan, runs)  # the ghosts: each tracker's run of the first seed
    bad = [c for c, m in doc["results"].items() if not ex.run_ok(m)]
    if bad:
        # A baseline that fails is a result of the comparison, not a failure of the command.
        msg = (f"{', '.join(ex.LABELS[c] for c in bad)} diverged or collided "
               f"(see metrics 'diverged' and 'collisions' in comparison.json)")
        if args.strict:
            _error(msg)
            return 4
        print(f"{PROG}: warning: {msg}", file=sys.stderr)
    return 0


def _add_compare(subparsers) -> None:
    parser = subparsers.add_parser("compare", help="compare NL-, LPV- and LTI-MPC on one plan (Table 3)",
                                   description="Run all three trackers on one plan; print Table 3 beside the paper's.")
    _add_scenario_arg(parser)
    _add_plan_arg(parser)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--seeds", type=_positive_int, default=1, help="disturbance seeds per controller (default: 1)")
    parser.add_argument("--strict", action="store_true",
                        help="exit 4 when any tracker's run diverged or collided (default: a warning)")
    _add_loop_args(parser, plant_default="highfidelity")
    _add_view_args(parser)
    parser.set_defaults(handler=_cmd_compare)


def _cmd_diagram(args) -> int:
    from wl_drake.analysis import jobs as ex

    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = ex.output_dir(args.out)
    plan = ex.get_plan(scenario, args.plan, quiet=args.quiet)
    for p in ex.export_diagram(scenario, plan, controller=args.controller, plant=args.plant, settings=settings, out=out):
        print(f"wrote {p}")
    return 0


def _add_diagram(subparsers) -> None:
    from wl_drake.control import CONTROLLERS

    parser = subparsers.add_parser("diagram", help="export the diagram as Graphviz",
                                   description="Write the loading-cycle diagram as .dot (and .svg with Graphviz).")
    _add_scenario_arg(parser)
    _add_plan_arg(parser)
    parser.add_argument("--controller", choices=CONTROLLERS, default="lpv")
    parser.add_argument("--out", required=True, metavar="DIR")
    _add_loop_args(parser)
    parser.set_defaults(handler=_cmd_diagram)


def _cmd_plot(args) -> int:
    from wl_drake.analysis import jobs as ex

    def scenario_for(metrics):
        if args.scenario is not None:
            return scenario_from_args(args)
        shipped = shipped_scenarios()
        if metrics.get("scenario") in shipped:
            return load_scenario(shipped[metrics["scenario"]])
        raise UserError(f"run used scenario '{metrics.get('scenario')}', which is not shipped: pass --scenario FILE")

    for p in ex.redraw(args.run_dir, scenario_for):
        print(f"wrote {p}")
    return 0


def _add_plot(subparsers) -> None:
    parser = subparsers.add_parser("plot", help="redraw the figures of a saved run",
                                   description="Redraw the figures of a run directory without simulating.")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    _add_scenario_arg(parser)
    parser.set_defaults(handler=_cmd_plot)


def _cmd_burden(args) -> int:
    from wl_drake.analysis import jobs as ex

    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = ex.output_dir(args.out)
    plan = ex.get_plan(scenario, args.plan, quiet=args.quiet)
    doc = ex.burden(scenario, plan, plant=args.plant, settings=settings, horizons=args.horizons,
                    controllers=args.controllers, out=out, quiet=args.quiet, repeats=args.repeats)
    print(ex.burden_table(doc))
    print(f"wrote {out}/burden.json and burden.png")
    return 0


def _add_burden(subparsers) -> None:
    from wl_drake.control import CONTROLLERS

    parser = subparsers.add_parser("burden", help="per-step cost of each tracker vs the horizon (Fig. 8)",
                                   description="Closed loop for each tracker and horizon on one plan; "
                                               "per-step time of the tracker update (median, p5, p95, max).")
    _add_scenario_arg(parser)
    _add_plan_arg(parser)
    parser.add_argument("--horizons", type=_positive_int, nargs="+", default=[5, 10, 15, 20, 30, 40])
    parser.add_argument("--controllers", choices=CONTROLLERS, nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--repeats", type=_positive_int, default=1,
                        help="cycles per tracker and horizon, interleaved, step times pooled (default: 1)")
    parser.add_argument("--out", required=True, metavar="DIR")
    _add_loop_args(parser)
    parser.set_defaults(handler=_cmd_burden)


def _cmd_sweep(args) -> int:
    from wl_drake.analysis import jobs as ex
    from wl_drake.analysis.sweep import sweep as sweep

    if args.scheduler and args.workers is not None:
        raise UserError("--workers sizes the local cluster; it cannot be combined with --scheduler")
    scenario = scenario_from_args(args)
    settings = settings_from_args(args)
    out = ex.output_dir(args.out)
    plan = sweep.load_plan_for(scenario, args.plan, out, args.resume, quiet=args.quiet)
    doc = sweep.run_sweep(scenario, plan, out=out, n=args.n, controllers=args.controllers, plant=args.plant,
                          settings=settings, seed=args.sweep_seed, workers=args.workers, scheduler=args.scheduler,
                          resume=args.resume, quiet=args.quiet)
    print(sweep.summary_table(doc))
    print(f"wrote {out}/sweep.csv, summary.json and sweep.png")
    return 0


def _add_sweep(subparsers) -> None:
    from wl_drake.control import CONTROLLERS, FORMULATIONS, SOLVERS
    from wl_drake.sim import PLANTS

    parser = subparsers.add_parser(
        "sweep", help="Monte Carlo sweep over random offsets, payload, actuator lags and seeds",
        description="Run each controller on n random draws (lateral offset +-1 m, heading +-0.1 rad, payload "
                    "+-30 %, actuator lags +-50 %, disturbance seed), in parallel with dask.distributed; "
                    "writes sweep.csv (row by row), summary.json and sweep.png.")
    _add_scenario_arg(parser)
    _add_plan_arg(parser)
    parser.add_argument("--n", type=_positive_int, default=500, help="runs per controller (default: 500)")
    parser.add_argument("--controllers", choices=CONTROLLERS, nargs="+", default=list(CONTROLLERS),
                        help="trackers to sweep (default: all)")
    parser.add_argument("--plant", choices=PLANTS, default="highfidelity", help="plant model (default: highfidelity)")
    parser.add_argument("--seed", dest="sweep_seed", type=_nonneg_int, default=0,
                        help="seed of the random draws (default: 0)")
    parser.add_argument("--workers", type=_nonneg_int, default=None,
                        help="worker processes of the local Dask cluster (default: one per core; 0: serial)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                        help="use this existing Dask scheduler instead of a local cluster")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep in --out, skipping the runs already in sweep.csv")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--horizon", type=_positive_int, default=None, help="MPC horizon N (default: 10)")
    parser.add_argument("--solver", choices=SOLVERS, default=None, help="QP solver of LPV-/LTI-MPC (default: clarabel)")
    parser.add_argument("--formulation", choices=FORMULATIONS, default=None,
                        help="'physical' keeps the input-rate bounds (default), 'paper' drops them")
    parser.add_argument("--settings", metavar="FILE", default=None, help="YAML/JSON file of CycleSettings overrides")
    parser.add_argument("--inject-solver-failure-rate", type=_probability, default=None, metavar="P",
                        help="treat each tracker solve as failed with probability P (fault injection)")
    parser.add_argument("--sensor-dropout-rate", type=_probability, default=None, metavar="P",
                        help="lose each measurement sample with probability P, holding the last (fault injection)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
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
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
