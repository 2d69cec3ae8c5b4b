"""The study commands' parsers: ``burden``, ``sweep``, ``identify`` and ``operate``.

The commands that run many closed loops (a study of the trackers' cost, a Monte Carlo sweep, the
plant's identification, a working shift); :func:`wl_drake.cli.parser.build_parser` adds them after
the single-run commands. Like every parser they import only light modules (option choices and
limits); each handler's module is imported when its command runs (:mod:`wl_drake.cli.handlers`).
"""

from wl_drake.analysis import MAX_REPEATS, MAX_RUNS, max_workers
from wl_drake.cli.handlers import COMMANDS, command_handler
from wl_drake.cli.options import (
    add_controller_arg,
    add_controllers_arg,
    add_fault_args,
    add_loop_args,
    add_mpc_args,
    add_out_arg,
    add_plan_arg,
    add_planner_model_args,
    add_plant_arg,
    add_quiet_arg,
    add_scenario_arg,
    finite_float,
    int_in,
    nonneg_int,
    positive_int,
)
from wl_drake.planning.shift_settings import FREE_STARTS, ShiftSettings

DEFAULT_HORIZONS = [5, 10, 15, 20, 30, 40]
"""The horizons ``burden`` times by default (the paper's Fig. 8 spans 5-40)."""


def add_burden(subparsers) -> None:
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
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_burden"))


def add_sweep(subparsers) -> None:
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
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_sweep"))


def add_identify(subparsers) -> None:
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
    parser.set_defaults(handler=command_handler(COMMANDS, "cmd_identify"))


MAX_CYCLES = 10_000
"""The most cycles one shift runs (a typo guard: a 200-cycle shift takes about two hours here)."""


def add_operate(subparsers) -> None:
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
    # 'fixed' in a shift is the shortest-half search; 'free' one solve per half (SHIFT_TIMING).
    add_planner_model_args(
        parser,
        timing_default="free",
        fixed_means="the shortest half that plans (the search over N)",
        collision_default="outline, a shift's SHIFT_COLLISION_MODEL",
    )
    parser.add_argument(
        "--plan-ahead",
        choices=("on", "off"),
        default=None,
        help="plan each cycle while the one before it is driven, from where its plan ends (default: on); "
        "off: from the measured pose once the machine stopped, which waits for the plan",
    )
    parser.add_argument(
        "--plan-latency",
        type=finite_float,
        default=None,
        metavar="S",
        help="simulated seconds from a cycle's planning request to its plan, per start solved (--plan-starts), "
        f"the machine waiting when it is later than due (default: {ShiftSettings().plan_latency_s:g}; never "
        "the measured wall time)",
    )
    parser.add_argument(
        "--plan-starts",
        nargs="+",
        choices=FREE_STARTS,
        default=None,
        metavar="START",
        help="where each free-time half's solve starts, the shortest kept: warm (the last cycle's), cold "
        "(the search's guess), relaxed (the points' solution, then the outline's) "
        f"(default: {' '.join(ShiftSettings().free_starts)})",
    )
    parser.add_argument(
        "--plan-workers",
        type=int_in(0, 1),
        default=1,
        help="processes that plan beside the simulation: 1 (default) plans in a second process while this "
        "one simulates, 0 in this one; the shift's rows are the same, only its wall time differs",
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
        handler=command_handler("wl_drake.cli.shift", "cmd_operate"),
        inject_solver_failure_rate=None,
        sensor_dropout_rate=None,
    )
