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
serve      the controller in real time over LCM, paced by the machine's state
machine    the machine (plant, speed loop) in real time over LCM; the files of run
replay     a machine's run from its LCM log: the files of run

This module holds the single-run commands' parsers (validate .. plot), :func:`build_parser` and
:func:`main`; the study commands' (burden, sweep, identify, operate) are in
:mod:`wl_drake.cli.study_parsers`.

Adding a command: write ``_add_<command>(subparsers)`` (``add_<command>`` in
:mod:`wl_drake.cli.study_parsers` for a study) that creates its parser from the shared
options of :mod:`wl_drake.cli.options` (``add_scenario_arg``, ``add_loop_args``, ...), every
option with a help text, and sets ``handler=command_handler(COMMANDS, "cmd_<command>")``
(:mod:`wl_drake.cli.handlers`), a function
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

from wl_drake.analysis import MAX_SEEDS
from wl_drake.cli.handlers import COMMANDS, command_handler
from wl_drake.cli.messages import PROG, OneLineParser, error
from wl_drake.cli.options import (
    add_controller_arg,
    add_controllers_arg,
    add_loop_args,
    add_out_arg,
    add_plan_arg,
    add_planner_model_args,
    add_quiet_arg,
    add_scenario_arg,
    add_view_args,
    int_in,
)
from wl_drake.cli.realtime_parsers import add_machine, add_replay, add_serve
from wl_drake.cli.study_parsers import add_burden, add_identify, add_operate, add_sweep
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
from wl_drake.version import __version__


def _add_validate(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check a scenario file and print a summary of the site",
        description="Load a scenario file, check every field and the poses' clearances, print a summary.",
    )
    add_scenario_arg(parser)
    parser.set_defaults(handler=command_handler("wl_drake.cli.validate", "cmd_validate"))


def _add_plan(subparsers) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan the loading cycle",
        description=("Plan both halves of the loading cycle with the NL-MPC planner (IPOPT; SNOPT for --timing free)."),
    )
    add_scenario_arg(parser)
    add_out_arg(parser, files="plan.json, plan.png")
    parser.add_argument(
        "--planner-solver",
        choices=("auto", "ipopt", "snopt"),
        default="auto",
        help="NLP solver (default: auto, IPOPT for fixed halves and SNOPT for --timing free)",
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
    parser.add_argument(
        "--speed-margin",
        type=float,
        default=0.0,
        metavar="F",
        help="fraction of the top speed and speed rate held back when planning, in [0, 0.5], leaving the "
        "trackers speed for feedback (default: 0, the paper's planner; a free-time half rides the limits "
        "otherwise: operate plans under 0.2)",
    )
    add_planner_model_args(parser)
    add_quiet_arg(parser)
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_plan"))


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
    add_planner_model_args(parser)
    add_loop_args(parser)
    add_view_args(parser)
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_run"))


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
    add_planner_model_args(parser)
    add_loop_args(parser, plant_default="highfidelity")
    add_view_args(parser)
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_compare"))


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
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_diagram"))


def _add_plot(subparsers) -> None:
    parser = subparsers.add_parser(
        "plot",
        help="redraw the figures of a saved run",
        description="Redraw the figures of a run directory without simulating.",
    )
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by `wl-drake run`")
    add_scenario_arg(parser)
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_plot"))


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
    add_burden(subparsers)
    add_sweep(subparsers)
    add_identify(subparsers)
    add_operate(subparsers)
    add_serve(subparsers)
    add_machine(subparsers)
    add_replay(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.command_line = [PROG, *argv]  # for the outputs' manifest.json
    try:
        with interrupts_raised():
            try:
                code = int(args.handler(args))
            except Exception:
                # An error the interrupt caused (an extension module's import cut short comes back as
                # ImportError, a solver's callback as RuntimeError) is the interrupt.
                raise_if_interrupted()
                raise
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
