"""The jobs behind the command line: plan, run, export diagrams, read saved runs and redraw them.

Each function takes parsed values (scenario, plan, settings), writes its files into a folder
it is given and returns data; the CLI (:mod:`wl_drake.cli`) and ``scripts/`` only parse
arguments, and hand the jobs the staging folder of an :class:`~wl_drake.analysis.outputs.OutputDir`.
``compare`` and ``burden`` have modules of their own (comparison, computational_burden).
"""

from __future__ import annotations

import csv
import json
import platform
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from wl_drake import strict_json
from wl_drake.analysis.metrics import NULL_REASONS as METRIC_NULL_REASONS
from wl_drake.analysis.metrics import compute_metrics
from wl_drake.analysis.outputs import drake_version
from wl_drake.analysis.report import plan_figure, run_figures
from wl_drake.control import controller_label, resolved_prediction_model, tracker_class, tracker_names
from wl_drake.errors import UserError
from wl_drake.planning import Plan, PlannerOptions, load_plan, plan_cycle
from wl_drake.sim import CycleSettings, RunResult, build_loading_cycle, plant_spec, simulate_cycle
from wl_drake.site import read_text
from wl_drake.version import __version__

LOG_COLUMNS = ("t", "x_r", "y_r", "theta", "gamma", "v_cmd", "gdot_cmd", "x_r_ref", "y_r_ref", "theta_ref", "gamma_ref")
RUN_FILES = ("metrics.json", "plan.json", "result.npz")
"""The files of a run folder that ``wl-drake plot`` reads."""


def say(msg: str) -> None:
    """Progress output of long jobs (stderr, so stdout stays parseable)."""
    print(msg, file=sys.stderr, flush=True)


def get_plan(scenario, plan_file=None, *, options: PlannerOptions | None = None, quiet=False, progress=None) -> Plan:
    """Load ``plan_file`` (refusing a plan of another scenario) or plan the cycle.

    ``progress``: the planner's progress callback (default: :func:`say`, none when ``quiet``).
    """
    if plan_file:
        return load_plan(plan_file, scenario)
    return plan_cycle(scenario, options, progress=None if quiet else (progress or say))


def save_plan_outputs(scenario, plan: Plan, out: Path) -> None:
    plan.save(out / "plan.json")
    plan_figure(scenario, plan).savefig(out / "plan.png", dpi=120)


def plan_summary(plan: Plan, scenario) -> str:
    """One line per half (status, iterations, time, cost, clearances) and what the clearances mean."""
    lines = [f"{h.name}: {h.status}, {h.iterations} iterations, {h.solve_time_s:.2f} s, cost {h.cost:.2f}, "
             f"min clearance {h.min_clearance_m:.3f} m, footprint {h.min_footprint_clearance_m:.3f} m"
             for h in plan.halves]
    lines.append(f"(min clearance: of the axle points (rear axle, joint, front axle), which the planner keeps "
                 f">= the safety distance {scenario.safety_distance:g} m; footprint: of the machine's outline, "
                 f"bucket excluded, reported only: it may reach into the pile and over the truck by design)")
    return "\n".join(lines)


def manifest(scenario, settings: CycleSettings, **extra) -> dict:
    """What made a result (versions, site, settings); embedded in metrics.json and comparison.json."""
    return {
        "wl_drake_version": __version__,
        "drake_version": drake_version(),
        "python": platform.python_version(),
        "scenario": scenario.name,
        "scenario_sha256": scenario.sha256(),
        "settings": asdict(settings),
        "seed": settings.seed,
        "created_unix_s": time.time(),
        **extra,
    }


def run_cycle(scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings,
              quiet: bool = False) -> tuple[RunResult, dict]:
    """Build and simulate one closed loop; returns the logs and the metrics."""
    diagram, systems = build_loading_cycle(scenario, plan, controller=controller, plant=plant, settings=settings)
    label = f"{controller_label(controller)} on the {plant} plant"

    def progress(t, t_final):
        if not quiet:
            say(f"  {label}: t = {t:5.1f} / {t_final:.1f} s")

    result = simulate_cycle(diagram, systems, scenario, plan, settings, progress=progress)
    metrics = compute_metrics(result, plan, scenario)
    core, spec = tracker_class(controller), plant_spec(plant)
    metrics.update(
        controller=controller,
        plant=plant,
        scenario=scenario.name,
        horizon=settings.mpc.horizon,
        solver=core.solver_name(settings.mpc),
        formulation=settings.mpc.formulation,
        representation=settings.mpc.representation,
        prediction_model=resolved_prediction_model(settings.mpc, spec.identified_model),
        estimator=settings.estimator.resolved(spec.estimator),
        weights=settings.mpc.weights,
        lateral_offset_m=settings.lateral_offset,
        seed=settings.seed,
        plan_articulation_margin_rad=plan.articulation_margin,
    )
    metrics.update(core.metrics(settings.mpc))
    return result, metrics


def run_summary(metrics: dict) -> str:
    """The one summary line of ``wl-drake run``: errors, solver failures (real and injected), collisions."""
    line = (f"{controller_label(metrics['controller'])} on the {metrics['plant']} plant: "
            f"mean |e| = {metrics['mean_abs_tracking_error_m']:.3f} m, max {metrics['max_tracking_error_m']:.3f} m, "
            f"solver failures {metrics['solver_failures']} real + {metrics.get('injected_failures', 0)} injected, ")
    if metrics.get("sensor_dropouts"):
        line += f"sensor dropouts {metrics['sensor_dropouts']} (injected), "
    status = metrics.get("status", "completed")
    line += f"collisions {metrics['collisions']}, wall time {metrics['wall_time_s']:.2f} s; {status}"
    for stop in metrics.get("safe_stops", []):
        x, y = stop["pose"][:2]
        line += (f"\nsafe stop at t = {stop['t_s']:.2f} s, rear axle ({x:.2f}, {y:.2f}) m: {stop['reason']} "
                 f"(predicted {stop['predicted_clearance_m']:.2f} m); the errors are taken up to the stop")
    return line


def run_ok(metrics: dict) -> bool:
    """A run that diverged, collided or produced non-finite values is not OK (a safe stop is)."""
    return not metrics["diverged"] and metrics["collisions"] == 0 and metrics["finite"]


def write_log_csv(result: RunResult, path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOG_COLUMNS)
        for row in np.column_stack([result.t, result.x, result.u_cmd, result.x_ref]):
            w.writerow([f"{v:.6g}" for v in row])


def save_result(result: RunResult, path: Path) -> None:
    """All arrays of a run (for `wl-drake plot`)."""
    np.savez_compressed(path, **{k: (np.asarray(v) if not isinstance(v, list) else np.array(v, dtype=str))
                                 for k, v in asdict(result).items()})


_RESULT_SHAPES = {"t": ("K",), "x": ("K", 4), "speed": ("K",), "u_cmd": ("K", 2), "x_ref": ("K", 4),
                  "step_times": ("S",), "step_success": ("S",), "step_status": ("S",), "step_injected": ("S",),
                  "step_t": ("S",), "step_u": ("S", 2), "wall_time_s": (), "sim_time_s": ()}
"""The arrays of result.npz and their shapes: K logged samples, S tracker steps."""


def _checked_arrays(path: Path, arrays: dict) -> dict:
    """``arrays`` after checking names, kinds and shapes against :data:`_RESULT_SHAPES`."""
    def bad(why):
        return UserError(f"{path}: not a result.npz of `wl-drake run` ({why})")

    missing = [k for k in _RESULT_SHAPES if k not in arrays]
    if missing:
        raise bad(f"missing {', '.join(missing)}")
    sizes: dict[str, int] = {}
    for name, shape in _RESULT_SHAPES.items():
        a = arrays[name]
        kind = "U" if name == "step_status" else "biuf"
        if a.dtype.kind not in kind:
            raise bad(f"{name}: {a.dtype} values")
        if a.ndim != len(shape):
            raise bad(f"{name}: {a.ndim}-dimensional, expected {len(shape)}")
        for n, want in zip(a.shape, shape):
            expected = sizes.setdefault(want, n) if isinstance(want, str) else want
            if n != expected:
                raise bad(f"{name}: shape {a.shape} does not match the other arrays")
    if sizes.get("K", 0) == 0:
        raise bad("no logged samples")
    return arrays


def load_result(path) -> RunResult:
    """Read a run's ``result.npz``; a file that is not one (corrupt, truncated, pickled, other
    arrays) is a :class:`~wl_drake.errors.UserError` naming it."""
    path = Path(path)
    try:
        data = np.load(path)  # allow_pickle=False: a pickled array is refused, never executed
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("a single array, not an .npz archive")
        with data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise UserError(f"{path}: not found") from None
    except Exception as e:  # noqa: BLE001 - whatever fails to parse (zip, zlib, pickle, npy header) is a bad file
        raise UserError(f"{path}: not a result.npz of `wl-drake run` ({type(e).__name__}: {e})") from None
    kw = _checked_arrays(path, arrays)
    known = {f.name for f in fields(RunResult)}
    # Scalars (times, counts, the supervisor's stop) come back as 0-d arrays; fields this
    # version lacks are dropped, and fields the file lacks keep their defaults.
    kw = {k: (v.item() if v.ndim == 0 else v) for k, v in kw.items() if k in known}
    kw["step_status"] = [str(s) for s in kw["step_status"]]
    return RunResult(**kw)


def write_run(out: Path, scenario, plan: Plan, result: RunResult, metrics: dict, settings: CycleSettings) -> None:
    metrics = dict(metrics)
    metrics["manifest"] = manifest(scenario, settings)
    strict_json.write_json(out / "metrics.json", strict_json.with_null_reasons(metrics, METRIC_NULL_REASONS))
    write_log_csv(result, out / "log.csv")
    save_result(result, out / "result.npz")
    plan.save(out / "plan.json")
    draw_run(out, scenario, plan, result, metrics["controller"])


def draw_run(out: Path, scenario, plan: Plan, result: RunResult, controller: str) -> list[Path]:
    paths = []
    for name, fig in run_figures(result, plan, scenario, controller).items():
        p = out / f"{name}.png"
        fig.savefig(p, dpi=110)
        paths.append(p)
    return paths


@dataclass(frozen=True)
class SavedRun:
    """A run folder written by ``wl-drake run``, read back (:func:`load_run`)."""

    folder: Path
    metrics: dict
    plan: Plan
    """The plan as saved; :func:`check_run_site` checks it against a site."""
    result: RunResult


def _read_metrics(path: Path) -> dict:
    text = read_text(path, "metrics file")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise UserError(f"{path}: not a metrics.json of `wl-drake run` "
                        f"(invalid JSON: {e.msg}, line {e.lineno})") from None
    if not isinstance(doc, dict):
        raise UserError(f"{path}: not a metrics.json of `wl-drake run` (a JSON {type(doc).__name__}, not an object)")
    if doc.get("controller") not in tracker_names():
        raise UserError(f"{path}: controller: not an installed tracker: {doc.get('controller')!r}; "
                        f"installed trackers: {', '.join(tracker_names())}")
    if not isinstance(doc.get("scenario"), str):
        raise UserError(f"{path}: scenario: expected the name of the run's site, got {doc.get('scenario')!r}")
    return doc


def load_run(run_dir) -> SavedRun:
    """Read a run folder (metrics.json, plan.json, result.npz), checking each file; every
    problem is a one-line :class:`~wl_drake.errors.UserError` naming the file."""
    folder = Path(run_dir)
    if not folder.is_dir():
        raise UserError(f"{folder}: not a run directory (not a folder)")
    for name in RUN_FILES:
        if not (folder / name).is_file():
            raise UserError(f"{folder}: not a run directory (missing {name}; written by `wl-drake run`)")
    metrics = _read_metrics(folder / "metrics.json")
    return SavedRun(folder, metrics, load_plan(folder / "plan.json"), load_result(folder / "result.npz"))


def check_run_site(run: SavedRun, scenario) -> None:
    """Refuse a site other than the run's (by the content hash its plan and metrics carry,
    as ``run --plan`` refuses a plan of another site), then re-verify the plan against it."""
    planned, here = run.plan.scenario_sha256, scenario.sha256()
    if planned != here:
        raise UserError(f"{run.folder}: the run was made on site '{run.plan.scenario}' (sha256 {planned[:12]}...), "
                        f"not on '{scenario.name}' (sha256 {here[:12]}...); pass the run's site with --scenario")
    recorded = (run.metrics.get("manifest") or {}).get("scenario_sha256", planned)
    if recorded != planned:
        raise UserError(f"{run.folder}: metrics.json (site sha256 {str(recorded)[:12]}...) and plan.json "
                        f"(sha256 {planned[:12]}...) are of different runs")
    load_plan(run.folder / "plan.json", scenario)


def export_diagram(scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings, out: Path) -> list[Path]:
    """Graphviz of the loading-cycle diagram; .svg too when `dot` is installed."""
    diagram, _ = build_loading_cycle(scenario, plan, controller=controller, plant=plant, settings=settings)
    stem = out / f"loading_cycle_{controller}_{plant}"
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(diagram.GetGraphvizString(max_depth=2))
    paths = [dot_path]
    dot = shutil.which("dot")
    if not dot:
        say("note: Graphviz's `dot` is not installed, so only the .dot file was written "
            "(install graphviz, e.g. `apt-get install graphviz`, for .svg)")
        return paths
    r = subprocess.run([dot, "-Tsvg", str(dot_path), "-o", str(stem.with_suffix(".svg"))],
                       capture_output=True, text=True)
    if r.returncode == 0:
        paths.append(stem.with_suffix(".svg"))
    else:
        stem.with_suffix(".svg").unlink(missing_ok=True)
        say(f"note: Graphviz's `dot` failed ({' '.join(r.stderr.split())[:200]}); only the .dot file was written")
    return paths
