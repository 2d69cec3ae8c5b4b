"""The jobs behind the command line: plan, run, export diagrams, redraw saved runs (a run's files are
written and read back by :mod:`wl_drake.store.runs`).

Each function takes parsed values (scenario, plan, settings), writes its files into a folder
it is given and returns data; the CLI (:mod:`wl_drake.cli`) and ``scripts/`` only parse
arguments, and hand the jobs the staging folder of an :class:`~wl_drake.store.outputs.OutputDir`.
``compare`` and ``burden`` have modules of their own (comparison, computational_burden).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from wl_drake import strict_json
from wl_drake.analysis.metrics import NULL_REASONS as METRIC_NULL_REASONS
from wl_drake.analysis.metrics import compute_metrics
from wl_drake.analysis.report import plan_figure, run_figures
from wl_drake.control import controller_label, resolved_prediction_model, tracker_class
from wl_drake.planning import Plan, PlannerOptions, load_plan, plan_cycle
from wl_drake.sim import CycleSettings, RunResult, build_loading_cycle, plant_spec, simulate_cycle
from wl_drake.store.runs import manifest, save_result, write_log_csv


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
    """One line per half (status, iterations, solve time, cost, the half's duration and steps of Ts,
    clearances) and what the clearances mean."""
    lines = [
        f"{h.name}: {h.status}, {h.iterations} iterations, {h.solve_time_s:.2f} s, cost {h.cost:.2f}, "
        f"{h.N * plan.Ts:.1f} s long ({h.N} steps of Ts = {plan.Ts:g} s), "
        f"min clearance {h.min_clearance_m:.3f} m, frames {h.min_frame_clearance_m:.3f} m"
        for h in plan.halves
    ]
    lines.append(
        f"(min clearance: of the axle points (rear axle, joint, front axle), the paper's point model, kept "
        f">= the safety distance {scenario.safety_distance:g} m; frames: of the machine's outline at the "
        f"knots, its rear and front frame (negative: inside an obstacle), bucket excluded: it may reach "
        f"into the pile and over the truck by design)"
    )
    return "\n".join(lines)


def run_cycle(
    scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings, quiet: bool = False
) -> tuple[RunResult, dict]:
    """Build and simulate one closed loop; returns the logs and the metrics."""
    diagram, systems = build_loading_cycle(scenario, plan, controller=controller, plant=plant, settings=settings)
    label = f"{controller_label(controller)} on the {plant} plant"

    def progress(t, t_final):
        if not quiet:
            say(f"  {label}: t = {t:5.1f} / {t_final:.1f} s")

    result = simulate_cycle(diagram, systems, scenario, plan, settings, progress=progress)
    metrics = compute_metrics(result, plan, scenario)
    metrics.update(run_metadata(scenario, plan, controller=controller, plant=plant, settings=settings))
    return result, metrics


def run_metadata(scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings) -> dict:
    """What a run's metrics say of its loop besides the measurements: tracker, plant, site, settings."""
    core, spec = tracker_class(controller), plant_spec(plant)
    meta = dict(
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
    meta.update(core.metrics(settings.mpc))
    return meta


def run_summary(metrics: dict) -> str:
    """The one summary line of ``wl-drake run``: errors, solver failures (real and injected), collisions."""
    line = (
        f"{controller_label(metrics['controller'])} on the {metrics['plant']} plant: "
        f"mean |e| = {metrics['mean_abs_tracking_error_m']:.3f} m, max {metrics['max_tracking_error_m']:.3f} m, "
        f"solver failures {metrics['solver_failures']} real + {metrics.get('injected_failures', 0)} injected, "
    )
    if metrics.get("sensor_dropouts"):
        line += f"sensor dropouts {metrics['sensor_dropouts']} (injected), "
    status = metrics.get("status", "completed")
    line += f"collisions {metrics['collisions']}, wall time {metrics['wall_time_s']:.2f} s; {status}"
    for stop in metrics.get("safe_stops", []):
        x, y = stop["pose"][:2]
        line += (
            f"\nsafe stop at t = {stop['t_s']:.2f} s, rear axle ({x:.2f}, {y:.2f}) m: {stop['reason']} "
            f"(predicted {stop['predicted_clearance_m']:.2f} m); the errors are taken up to the stop"
        )
    return line


def run_ok(metrics: dict) -> bool:
    """A run that diverged, collided or produced non-finite values is not OK (a safe stop is)."""
    return not metrics["diverged"] and metrics["collisions"] == 0 and metrics["finite"]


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


def export_diagram(
    scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings, out: Path
) -> list[Path]:
    """Graphviz of the loading-cycle diagram; .svg too when `dot` is installed."""
    diagram, _ = build_loading_cycle(scenario, plan, controller=controller, plant=plant, settings=settings)
    stem = out / f"loading_cycle_{controller}_{plant}"
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(diagram.GetGraphvizString(max_depth=2))
    paths = [dot_path]
    dot = shutil.which("dot")
    if not dot:
        say(
            "note: Graphviz's `dot` is not installed, so only the .dot file was written "
            "(install graphviz, e.g. `apt-get install graphviz`, for .svg)"
        )
        return paths
    r = subprocess.run(
        [dot, "-Tsvg", str(dot_path), "-o", str(stem.with_suffix(".svg"))], capture_output=True, text=True
    )
    if r.returncode == 0:
        paths.append(stem.with_suffix(".svg"))
    else:
        stem.with_suffix(".svg").unlink(missing_ok=True)
        say(f"note: Graphviz's `dot` failed ({' '.join(r.stderr.split())[:200]}); only the .dot file was written")
    return paths
