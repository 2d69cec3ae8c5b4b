"""Argument types and the options that several commands share, each written once.

A command's parser calls these helpers in the order its ``--help`` lists the options; the
values they parse become library inputs through :func:`scenario_from_args` and
:func:`settings_from_args`.
"""

import argparse
import math

from wl_drake import plugins
from wl_drake.control import ESTIMATORS, FORMULATIONS, REPLAN_POLICIES, SOLVERS, WEIGHT_PRESETS, tracker_names
from wl_drake.model.checks import INT32_MAX
from wl_drake.sim import CycleSettings, check_settings_for_site, plant_names
from wl_drake.site import (
    SETTINGS_MAX_MAGNITUDE,
    ConfigError,
    Scenario,
    check_document,
    load_scenario,
    load_typed,
    parse_document,
    read_text,
    resolve_scenario,
    shipped_scenarios,
)


def _integer(text: str, kind: str = "an integer") -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None


def _within_int32(v: int) -> int:
    # Every integer option ends in a solver option, a seed or a count; IPOPT, SNOPT, OSQP, Clarabel
    # and numpy's seeding read 32-bit ints, so a larger one would fail deep inside with a traceback.
    if v > INT32_MAX:
        raise argparse.ArgumentTypeError(f"must be <= {INT32_MAX} (a 32-bit integer), got {v}")
    return v


def positive_int(text: str) -> int:
    """Argument type: an integer in [1, 2^31 - 1]."""
    v = _integer(text, "a positive integer")
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {v}")
    return _within_int32(v)


def nonneg_int(text: str) -> int:
    """Argument type: an integer in [0, 2^31 - 1]."""
    v = _integer(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return _within_int32(v)


def int_in(low: int, high: int):
    """Argument type: an integer in [low, high] (absurd values are refused with the range)."""

    def parse(text: str) -> int:
        v = _integer(text)
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"must be an integer in [{low}, {high}], got {v}")
        return v

    return parse


def finite_float(text: str) -> float:
    """Argument type: a float that is neither nan nor infinite."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def probability(text: str) -> float:
    """Argument type: a float in [0, 1]."""
    v = finite_float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {v:g}")
    return v


def add_scenario_arg(parser: argparse.ArgumentParser) -> None:
    """``--scenario FILE``: a path, or the name of a shipped scenario (default: the shipped default)."""
    names = ", ".join(shipped_scenarios())
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        default=None,
        help=f"scenario file (YAML or JSON) or name of a shipped one ({names}); default: default",
    )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load the scenario chosen by ``--scenario`` (see :func:`add_scenario_arg`)."""
    return load_scenario(resolve_scenario(args.scenario))


def add_plan_arg(parser: argparse.ArgumentParser) -> None:
    """``--plan FILE``: a saved plan to track instead of planning again."""
    parser.add_argument(
        "--plan",
        metavar="FILE",
        default=None,
        help="reuse a saved plan.json (from `wl-drake plan`) instead of planning again",
    )


def add_out_arg(parser: argparse.ArgumentParser, *, files: str) -> None:
    """``--out DIR`` (required): the output folder, holding ``files`` and a manifest.json."""
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help=f"output folder (created if missing): {files} and manifest.json, moved into place when complete",
    )


def add_quiet_arg(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress output on stderr."""
    parser.add_argument("--quiet", action="store_true", help="no progress output")


# The choices are the installed trackers and plants (the registry's names, wl_drake/plugins.py): a plugin
# installed into the environment is a choice without a change here.


def add_controller_arg(parser: argparse.ArgumentParser, *, help: str) -> None:
    """``--controller``: the one tracker of a closed loop (default: lpv)."""
    parser.add_argument("--controller", choices=tracker_names(), default="lpv", help=help)


def add_controllers_arg(parser: argparse.ArgumentParser, *, help: str, default=None) -> None:
    """``--controllers``: the trackers of a study (any installed tracker; default: wl-drake's three)."""
    default = plugins.builtin_names(plugins.TRACKERS) if default is None else default
    parser.add_argument(
        "--controllers",
        choices=tracker_names(),
        nargs="+",
        default=list(default),
        metavar="NAME",
        help=f"{help}; installed: {', '.join(tracker_names())}",
    )


def add_plant_arg(parser: argparse.ArgumentParser, *, default: str) -> None:
    """``--plant``: the plant model the trackers drive (any installed plant)."""
    parser.add_argument("--plant", choices=plant_names(), default=default, help=f"plant model (default: {default})")


def add_mpc_args(parser: argparse.ArgumentParser, *, horizon_help: str = "MPC horizon N (default: 10)") -> None:
    """The tracker's settings: ``--horizon``, ``--solver``, ``--formulation``, and ``--settings FILE``."""
    parser.add_argument("--horizon", type=positive_int, default=None, help=horizon_help)
    parser.add_argument("--solver", choices=SOLVERS, default=None, help="QP solver of LPV-/LTI-MPC (default: clarabel)")
    parser.add_argument(
        "--formulation",
        choices=FORMULATIONS,
        default=None,
        help="'physical' keeps the input-rate bounds (default), 'paper' drops them",
    )
    parser.add_argument(
        "--weights",
        choices=WEIGHT_PRESETS,
        default=None,
        help="'smooth' adds the input-rate weight to Table 2's weights (default), 'paper' is Table 2 alone",
    )
    parser.add_argument(
        "--prediction-model",
        metavar="MODEL",
        default=None,
        help="the trackers' model of the speed loop and articulation servo: auto (default: the "
        "identified model on the high-fidelity plant, else lag), lag, none, identified, or a "
        "model.json of 'wl-drake identify'",
    )
    parser.add_argument(
        "--estimator",
        choices=ESTIMATORS,
        default=None,
        help="disturbance estimator for offset-free tracking: kf, none, or auto (default: kf on the "
        "high-fidelity plant, none on the kinematic plant)",
    )
    parser.add_argument("--settings", metavar="FILE", default=None, help="YAML/JSON file of CycleSettings overrides")


def add_fault_args(parser: argparse.ArgumentParser) -> None:
    """Fault injection (``--inject-solver-failure-rate``, ``--sensor-dropout-rate``) and the safety
    supervisor that guards against its consequences (``--supervisor on|off``)."""
    parser.add_argument(
        "--supervisor",
        choices=("on", "off"),
        default=None,
        help="the safety supervisor between tracker and plant: stops the machine before a frame of "
        "its outline (the axle points with --collision-model points) comes within its stop margin of an "
        "obstacle (default: on)",
    )
    parser.add_argument(
        "--replan",
        choices=REPLAN_POLICIES,
        default=None,
        help="replanning from the measured state: never (default: the one offline plan), start (the "
        "first half from the measured pose), deviation (when the tracking error exceeds 0.3 m, "
        "and after a safe stop), cusp (at each planned cusp and half start)",
    )
    parser.add_argument(
        "--inject-solver-failure-rate",
        type=probability,
        default=None,
        metavar="P",
        help="treat each tracker solve as failed with probability P (fault injection)",
    )
    parser.add_argument(
        "--sensor-dropout-rate",
        type=probability,
        default=None,
        metavar="P",
        help="lose each measurement sample with probability P, holding the last (fault injection)",
    )


def add_loop_args(parser: argparse.ArgumentParser, *, plant_default: str = "kinematic", **mpc) -> None:
    """The options of one closed loop (run, compare, diagram, burden), read by :func:`settings_from_args`;
    ``mpc``: keywords of :func:`add_mpc_args`.

    The sweep draws the offset and the seed per run, so it adds the other parts itself.
    """
    add_plant_arg(parser, default=plant_default)
    add_mpc_args(parser, **mpc)
    parser.add_argument(
        "--lateral-offset",
        type=finite_float,
        default=None,
        metavar="M",
        help="initial lateral offset of the rear axle, + to the left (default: 0.5)",
    )
    parser.add_argument("--seed", type=nonneg_int, default=None, help="disturbance/noise/fault seed (default: 0)")
    add_fault_args(parser)
    add_quiet_arg(parser)


def add_view_args(parser: argparse.ArgumentParser) -> None:
    """``--meshcat`` and ``--html FILE``: replay the logged runs (see ``commands._view``)."""
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="replay the cycle live in Meshcat after the run (prints the URL on stderr; "
        "on a terminal, Enter starts the replay and Enter quits)",
    )
    parser.add_argument(
        "--html",
        metavar="FILE",
        default=None,
        help="save the cycle as a self-contained Meshcat HTML recording that plays offline",
    )


_SETTING_FLAGS = {
    "horizon": ("mpc", "horizon"),
    "solver": ("mpc", "qp", "solver"),
    "formulation": ("mpc", "formulation"),
    "weights": ("mpc", "weights"),
    "prediction_model": ("mpc", "prediction_model"),
    "estimator": ("estimator", "kind"),
    "replan": ("replan", "policy"),
    "lateral_offset": ("lateral_offset",),
    "seed": ("seed",),
    "inject_solver_failure_rate": ("inject_solver_failure_rate",),
    "sensor_dropout_rate": ("sensor_dropout_rate",),
    "supervisor": ("supervisor", "enabled"),
    "collision_model": ("supervisor", "collision_model"),
}
"""Command-line flags that set a field of CycleSettings (flag dest -> field path). ``--collision-model``
sets the supervisor's with the planner's (:func:`add_planner_model_args`): one model for a run."""


def settings_from_args(args, scenario: Scenario | None = None) -> CycleSettings:
    """CycleSettings from ``--settings FILE`` with the explicit flags on top, loaded and validated once;
    with ``scenario``, also the checks that need its vehicle (:func:`~wl_drake.sim.check_settings_for_site`)."""
    file = getattr(args, "settings", None)
    data = parse_document(read_text(file, "settings file"), str(file), empty={}) if file else {}
    given = {}  # field path -> the flag that set it, so that its error names what the user typed
    for dest, path in _SETTING_FLAGS.items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        given[".".join(path)] = "--" + dest.replace("_", "-")
        value = {"on": True, "off": False}.get(value, value) if dest == "supervisor" else value
        node = data
        for key in path[:-1]:
            node = node.setdefault(key, {}) if isinstance(node, dict) else node
        if isinstance(node, dict):
            node[path[-1]] = value
    source = str(file) if file else "settings"
    try:
        settings = load_typed(CycleSettings, data, source=source)
        # The fields' own ranges first (their messages say more), then the cap on every other number.
        check_document(CycleSettings, data, source=source, max_magnitude=SETTINGS_MAX_MAGNITUDE, units="")
        if scenario is not None:
            check_settings_for_site(settings, scenario.vehicle, source)
    except ConfigError as e:
        if e.path not in given:
            raise
        raise ConfigError(given[e.path], "", e.problem) from None
    return settings


def add_planner_model_args(
    parser: argparse.ArgumentParser,
    *,
    timing_default: str = "fixed",
    fixed_means: str = "the site's N knots of Ts per half (the paper's 20 s)",
    collision_default: str = "outline, the planner's DEFAULT_COLLISION_MODEL",
) -> None:
    """``--collision-model outline|points`` and ``--timing fixed|free``: what the planner keeps from the
    obstacles and whether its halves have the site's N knots (:class:`~wl_drake.planning.PlannerOptions`)."""
    parser.add_argument(
        "--collision-model",
        choices=("outline", "points"),
        default=None,
        help="what the planner keeps from the obstacles: 'outline' the frames (and the bucket where it may "
        "not enter) by the site's outline_safety_distance, 'points' the paper's rear axle, joint and front "
        "axle by its safety_distance (the paper's setting, with --scenario paper); the safety supervisor "
        f"guards the same (default: {collision_default})",
    )
    parser.add_argument(
        "--timing",
        choices=("fixed", "free"),
        default=timing_default,
        help=f"'fixed': {fixed_means}; 'free': each half as short as "
        f"it plans, one solve with the knot interval free, resampled at Ts (default: {timing_default})",
    )
