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
identify   system identification of the plant's speed loop and articulation servo: model.json
operate    a working shift: many cycles in a row, the truck placed anew each cycle; cycles.csv, shift.json

Adding a command: write ``_add_<command>(subparsers)`` that creates its parser from the shared
options of :mod:`wl_drake.cli.options` (``add_scenario_arg``, ``add_loop_args``, ...), every
option with a help text, and sets ``handler=_handler(COMMANDS, "cmd_<command>")``, a function
``cmd_<command>(args) -> int`` of :mod:`wl_drake.cli.commands` imported only when the command runs
(the parser itself imports only light modules: option choices and limits, never a job's module);
then call it from :func:`build_parser`. A word argparse refuses (an unknown option, a bad value) is
one line too, ``wl-drake <command>: error: <message>``, exit code 2. Bad input raises
:class:`~wl_drake.errors.UserError` (a :class:`~wl_drake.site.ScenarioError` is one); :func:`main`
prints it as one line ``wl-drake: error: <message>`` on stderr and returns the error's exit code
(2 for bad input, 3 when planning fails, 5 when the simulation cannot be carried to its end), no
traceback; a Ctrl-C (SIGINT) is one line ``wl-drake: error: interrupted`` and exit code 130, a
SIGTERM ``wl-drake: error: terminated (SIGTERM)`` and exit code 143, whichever solver or callback
was running (:func:`~wl_drake.errors.interrupts_raised`), the outputs' staging removed.
"""

import argparse
import os
import sys
from importlib import import_module

from wl_drake.analysis import MAX_REPEATS, MAX_RUNS, MAX_SEEDS, max_workers
from wl_drake.cli.messages import PROG, OneLineParser, error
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
    finite_float,
    int_in,
    nonneg_int,
    positive_int,
)
from wl_drake.control import PAPER_ORDER
from wl_drake.errors import (
    Interrupted,
    PlanningError,
    SimulationError,
    UserError,
    interrupts_raised,
    raise_if_interrupted,
)
from wl_drake.model.checks import MAX_ITERATIONS
from wl_drake.planning.shift_settings import ShiftSettings
from wl_drake.version import __version__

DEFAULT_HORIZONS = [5, 10, 15, 20, 30, 40]
"""The horizons ``burden`` times by default (the paper's Fig. 8 spans 5-40)."""
COMMANDS = "wl_drake.cli.commands"
"""The module of most handlers (``validate`` and ``operate`` have their own)."""


def _handler(module: str, name: str):
    """The handler ``module.name``, imported when the command runs: building the parser imports no
    command's modules (figures, Dask, the simulator), so ``validate`` or ``--help`` starts at once."""

    def handler(args: argparse.Namespace) -> int:
        return getattr(import_module(module), name)(args)

    handler.__name__ = handler.__qualname__ = name
    return handler


def _add_validate(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check a scenario file and print a summary of the site",
        description="Load a scenario file, check every field and the poses' clearances, print a summary.",
    )
    add_scenario_arg(parser)
    parser.set_defaults(handler=_handler("wl_drake.cli.validate", "cmd_validate"))


def _add_plan(subparsers) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan the loading cycle",
        description=("Plan both halves of the loading cycle with the NL-MPC planner (IPOPT)."),
    )
    add_scenario_arg(parser)
    add_out_arg(parser, files="plan.json, plan.png")
    parser.add_argument(
        "--planner-solver", choices=("ipopt", "snopt"), default="ipopt", help="NLP solver (default: ipopt)"
    )
    parser.add_argument(
        "--max-iterations",
        type=int_in(1, MAX_ITERATIONS),
        default=3000,
        help="solver iteration limit per half; a plan not found within it exits 3 (default: 3000)",
    )
    parser.add_argument(
        "--articulation-margin",
        type=float,
        default=0.0,
        metavar="RAD",
        help="plan with |gamma| <= gamma_max - RAD, leaving the trackers articulation for feedback "
        "(default: 0, the paper's planner; docs/results.md measures 0.03)",
    )
    add_quiet_arg(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_plan"))


def _add_run(subparsers) -> None:
    parser = subparsers.add_parser(
        "run",
        help="track the loading cycle with one controller",
        description="Plan (or load a plan) and run the closed-loop loading cycle.",
    )
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_controller_arg(parser, help="tracker (default: lpv)")
    add_out_arg(parser, files="metrics.json, log.csv, result.npz, plan.json, the figures")
    add_loop_args(parser)
    add_view_args(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_run"))


def _add_compare(subparsers) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare NL-, LPV- and LTI-MPC on one plan (Table 3)",
        description="Run the trackers (default: the paper's three) on one plan; print Table 3 beside the paper's.",
    )
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_controllers_arg(
        parser,
        default=PAPER_ORDER,
        help="trackers to compare, tabled in the paper's order (NL, LPV, LTI), others after them (default: nl lpv lti)",
    )
    add_out_arg(parser, files="comparison.json, fig5-7, plan.json")
    parser.add_argument(
        "--seeds",
        type=int_in(1, MAX_SEEDS),
        default=1,
        help="disturbance seeds per controller, seed .. seed + K - 1; the table shows means over them (default: 1)",
    )
    parser.add_argument(
        "--strict", action="store_true", help="exit 4 when any tracker's run diverged or collided (default: a warning)"
    )
    add_loop_args(parser, plant_default="highfidelity")
    add_view_args(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_compare"))


def _add_diagram(subparsers) -> None:
    parser = subparsers.add_parser(
        "diagram",
        help="export the diagram as Graphviz",
        description="Write the loading-cycle diagram as .dot (and .svg with Graphviz).",
    )
    add_scenario_arg(parser)
    add_plan_arg(parser)
    add_controller_arg(parser, help="tracker whose loop is drawn (default: lpv)")
    add_out_arg(parser, files="loading_cycle_<controller>_<plant>.dot (and .svg), added to the folder's diagrams")
    add_loop_args(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_diagram"))


def _add_plot(subparsers) -> None:
    parser = subparsers.add_parser(
        "plot",
        help="redraw the figures of a saved run",
        description="Redraw the figures of a run directory without simulating.",
    )
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by `wl-drake run`")
    add_scenario_arg(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_plot"))


def _add_burden(subparsers) -> None:
    parser = subparsers.add_parser(
        "burden",
        help="per-step cost of each tracker vs the horizon (Fig. 8)",
        description="Closed loop for each tracker and horizon on one plan; "
        "per-step time of the tracker update (median, p5, p95, max).",
    )
    add_scenario_arg(parser)
    add_plan_arg(parser)
    parser.add_argument(
        "--horizons",
        type=positive_int,
        nargs="+",
        default=DEFAULT_HORIZONS,
        metavar="N",
        help="MPC horizons to time, one closed loop per tracker and horizon; each replaces "
        "--settings' mpc.horizon (default: 5 10 15 20 30 40)",
    )
    add_controllers_arg(parser, help="trackers to time (default: lpv lti nl; the LPV/LTI ratio needs lpv and lti)")
    parser.add_argument(
        "--repeats",
        type=int_in(1, MAX_REPEATS),
        default=1,
        help="cycles per tracker and horizon, interleaved, step times pooled (default: 1)",
    )
    add_out_arg(parser, files="burden.json, burden.png")
    # --horizon stays an option so that it is refused (cmd_burden), not taken for an abbreviation of --horizons.
    add_loop_args(parser, horizon_help="not for burden, which times each of --horizons (an error here)")
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_burden"))


def _add_sweep(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="Monte Carlo sweep over random offsets, payload, actuator lags and seeds",
        description="Run each controller on n random draws (lateral offset +-1 m, heading +-0.1 rad, payload "
        "+-30 %, actuator lags +-50 %, disturbance seed), in parallel with dask.distributed; "
        "writes sweep.csv (row by row), summary.json and sweep.png.",
    )
    add_scenario_arg(parser)
    add_plan_arg(parser)
    parser.add_argument("--n", type=int_in(1, MAX_RUNS), default=500, help="runs per controller (default: 500)")
    add_controllers_arg(parser, help="trackers to sweep (default: lpv lti nl)")
    add_plant_arg(parser, default="highfidelity")
    # The draws' seed, not the closed loop's: each run's disturbance seed is one of the draws.
    parser.add_argument(
        "--seed", dest="sweep_seed", type=nonneg_int, default=0, help="seed of the random draws (default: 0)"
    )
    parser.add_argument(
        "--workers",
        type=int_in(0, max_workers()),
        default=None,
        help="worker processes of the local Dask cluster (default: one per core; 0: serial)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        default=None,
        help="use this existing Dask scheduler instead of a local cluster",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out, skipping the runs already in sweep.csv"
    )
    parser.add_argument(
        "--lateral-range",
        type=finite_float,
        default=None,
        metavar="M",
        help="half-width of the uniform initial lateral offset (default: 1.0 m)",
    )
    parser.add_argument(
        "--heading-range",
        type=finite_float,
        default=None,
        metavar="RAD",
        help="half-width of the uniform initial heading offset (default: 0.1 rad)",
    )
    add_out_arg(
        parser, files="sweep.csv (written row by row, resumable), sweep_config.json, plan.json, summary.json, sweep.png"
    )
    add_mpc_args(parser)
    add_fault_args(parser)
    add_quiet_arg(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_sweep"))


def _add_identify(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify",
        help="identify the plant's speed loop and articulation servo, empty and loaded",
        description="Step and chirp tests through the trackers' ports (v_ref through the speed controller, the "
        "articulation-rate command), empty and loaded; fits a second-order model with dead time to "
        "the speed loop and a first-order lag with rate limit to the articulation; prints the fit "
        "on a held-out signal and, with --out, writes model.json and identification.png.",
    )
    add_scenario_arg(parser)
    add_plant_arg(parser, default="highfidelity")
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output folder (created if missing): model.json, identification.png and "
        "manifest.json, moved into place when complete (default: print only)",
    )
    parser.add_argument(
        "--seed",
        type=nonneg_int,
        default=0,
        help="the plant's seed (ground field and noise of the high-fidelity plant; default: 0)",
    )
    parser.add_argument(
        "--settings",
        metavar="FILE",
        default=None,
        help="YAML/JSON file of CycleSettings overrides (the plant's and the speed controller's parameters are read)",
    )
    add_quiet_arg(parser)
    parser.set_defaults(handler=_handler(COMMANDS, "cmd_identify"))


MAX_CYCLES = 10_000
"""The most cycles one shift runs (a typo guard: a 200-cycle shift takes about two hours here)."""


def _add_operate(subparsers) -> None:
    parser = subparsers.add_parser(
        "operate",
        help="a working shift: many loading cycles in a row, the truck placed anew each cycle",
        description="Run K loading cycles in one diagram and one Simulator: each cycle is planned from the "
        "machine's measured pose to this cycle's truck and back to the pile, the halves as short as "
        "they plan; replanning 'deviation' and the supervisor on. Writes cycles.csv (row by row), "
        "paths.csv, shift.json, shift.png and shift_state.pkl (for --resume), and manifest.json (the "
        "folder is one set: complete when the shift ends). A shift in which no cycle ran (every truck "
        "pose skipped) exits 3.",
    )
    add_scenario_arg(parser)
    parser.add_argument("--cycles", type=int_in(1, MAX_CYCLES), required=True, help="loading cycles to run")
    add_controller_arg(parser, help="tracker (default: lpv)")
    add_plant_arg(parser, default="highfidelity")
    parser.add_argument(
        "--truck-region",
        type=finite_float,
        nargs=4,
        metavar=("X0", "X1", "Y0", "Y1"),
        default=None,
        help="box the truck's centre is drawn in, uniformly, per cycle (default: the site file's truck_placement)",
    )
    parser.add_argument(
        "--truck-yaw-range",
        type=finite_float,
        default=None,
        metavar="RAD",
        help="half-width of the truck's yaw draw about its site-file yaw (default: the site file's)",
    )
    parser.add_argument(
        "--truck-poses",
        metavar="FILE",
        default=None,
        help="one truck pose per cycle, {poses: [{x, y, yaw}, ...]} (instead of the draw)",
    )
    parser.add_argument(
        "--seed",
        type=nonneg_int,
        default=None,
        help="seed of the truck draws and of the plant's disturbances (default: 0)",
    )
    parser.add_argument(
        "--lateral-offset",
        type=finite_float,
        default=None,
        metavar="M",
        help="the first cycle's start, left of the loading pose (default: 0 m)",
    )
    parser.add_argument(
        "--replan",
        choices=("never", "deviation", "cusp"),
        default=None,
        help="replanning within a cycle (default: deviation)",
    )
    parser.add_argument("--supervisor", choices=("on", "off"), default=None, help="the safety supervisor (default: on)")
    parser.add_argument(
        "--max-iterations",
        type=positive_int,
        default=None,
        help=f"IPOPT's limit per try of the shortest-half search (default: {ShiftSettings().search_iterations})",
    )
    parser.add_argument(
        "--speed-margin",
        type=finite_float,
        default=None,
        metavar="F",
        help="fraction of the top speed and speed rate held back when planning each cycle, in "
        f"[0, 0.5] (default: {ShiftSettings().speed_margin:g}; 0 plans at the limits; the "
        "trackers keep them)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the shift in --out from its last finished cycle (same options)"
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    parser.add_argument(
        "--html",
        metavar="FILE",
        default=None,
        help="also save the whole shift as a self-contained Meshcat HTML recording (the trucks "
        "where they stood, the loader driving every cycle)",
    )
    add_mpc_args(parser)
    add_quiet_arg(parser)
    parser.set_defaults(
        handler=_handler("wl_drake.cli.shift", "cmd_operate"), inject_solver_failure_rate=None, sensor_dropout_rate=None
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = OneLineParser(
        prog=PROG, description="Plan and track the Y-shaped loading cycle of an articulated wheel loader (wl_drake)."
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
    _add_identify(subparsers)
    _add_operate(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.command_line = [PROG, *argv]  # for the outputs' manifest.json
    try:
        with interrupts_raised():
            code = int(args.handler(args))
            raise_if_interrupted()  # one that something swallowed: the command did not finish
            return code
    except (UserError, PlanningError, SimulationError) as e:
        error(str(e))
        return int(getattr(e, "exit_code", 2))
    except KeyboardInterrupt as e:  # Interrupted (SIGINT, SIGTERM), or Python's own KeyboardInterrupt
        stop = e if isinstance(e, Interrupted) else Interrupted()
        error(stop.message)
        return stop.exit_code
    except BrokenPipeError:
        # stdout closed early (`wl-drake ... | head`): not an error of ours; silence the
        # interpreter's own report at exit by pointing stdout at devnull.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
