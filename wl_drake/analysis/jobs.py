"""The jobs behind the command line: plan, run, compare, export diagrams, redraw plots.

Each function takes parsed values (scenario, plan, settings), writes its files and
returns data; the CLI (:mod:`wl_drake.cli`) and ``scripts/`` only parse arguments.
"""

from __future__ import annotations

import csv
import importlib.metadata
import json
import platform
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from wl_drake.analysis.metrics import compute_metrics
from wl_drake.analysis.report import (
    angles_figure,
    burden_figure,
    commands_figure,
    plan_figure,
    run_figures,
    tracking_figure,
)

# LABELS is the registry's, kept here only for analysis/__init__.py and sweep.py, which still import it
# from this module; drop it once they import wl_drake.control's.
from wl_drake.control import LABELS, controller_label  # noqa: F401
from wl_drake.errors import UserError
from wl_drake.planning import Plan, PlannerOptions, load_plan, plan_cycle
from wl_drake.sim import CycleSettings, RunResult, build_loading_cycle, simulate_cycle
from wl_drake.version import __version__

PAPER_TABLE3 = {"nl": 0.103, "lpv": 0.120, "lti": 0.246}
"""The paper's mean absolute tracking errors (m), Table 3."""
LOG_COLUMNS = ("t", "x_r", "y_r", "theta", "gamma", "v_cmd", "gdot_cmd", "x_r_ref", "y_r_ref", "theta_ref", "gamma_ref")


def say(msg: str) -> None:
    """Progress output of long jobs (stderr, so stdout stays parseable)."""
    print(msg, file=sys.stderr, flush=True)


def output_dir(path) -> Path:
    """Create the output directory or fail with a clear message."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".wl_drake_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UserError(f"--out {path}: cannot write there ({e.strerror or e})") from None
    return out


def drake_version() -> str:
    try:
        return importlib.metadata.version("drake")
    except Exception:  # noqa: BLE001 - a version string is informative only
        return "unknown"


def get_plan(scenario, plan_file=None, *, options: PlannerOptions | None = None, quiet=False) -> Plan:
    """Load ``plan_file`` (refusing a plan of another scenario) or plan the cycle."""
    if plan_file:
        return load_plan(plan_file, scenario)
    return plan_cycle(scenario, options, progress=None if quiet else say)


def save_plan_outputs(scenario, plan: Plan, out: Path) -> None:
    plan.save(out / "plan.json")
    plan_figure(scenario, plan).savefig(out / "plan.png", dpi=120)


def manifest(scenario, settings: CycleSettings, **extra) -> dict:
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
    metrics.update(
        controller=controller,
        plant=plant,
        scenario=scenario.name,
        horizon=settings.mpc.horizon,
        solver=settings.mpc.nl_solver if controller == "nl" else settings.mpc.solver,
        formulation=settings.mpc.formulation,
        representation=settings.mpc.representation,
        lateral_offset_m=settings.lateral_offset,
        seed=settings.seed,
        plan_articulation_margin_rad=plan.articulation_margin,
    )
    if controller == "lti":
        metrics["lti_linearization"] = settings.mpc.lti_linearization
    return result, metrics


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


def load_result(path: Path) -> RunResult:
    d = np.load(path)
    kw = {k: d[k] for k in d.files}
    kw["step_status"] = [str(s) for s in kw["step_status"]]
    kw["wall_time_s"] = float(kw["wall_time_s"])
    kw["sim_time_s"] = float(kw["sim_time_s"])
    if "sensor_dropouts" in kw:
        kw["sensor_dropouts"] = int(kw["sensor_dropouts"])
    return RunResult(**kw)


def write_run(out: Path, scenario, plan: Plan, result: RunResult, metrics: dict, settings: CycleSettings) -> None:
    metrics = dict(metrics)
    metrics["manifest"] = manifest(scenario, settings)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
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


def redraw(run_dir, scenario_loader) -> list[Path]:
    """Redraw the figures of a saved run without simulating."""
    run_dir = Path(run_dir)
    for name in ("metrics.json", "plan.json", "result.npz"):
        if not (run_dir / name).exists():
            raise UserError(f"{run_dir}: not a run directory (missing {name}; written by `wl-drake run`)")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    plan = load_plan(run_dir / "plan.json")
    scenario = scenario_loader(metrics)
    return draw_run(run_dir, scenario, plan, load_result(run_dir / "result.npz"), metrics["controller"])


def run_ok(metrics: dict) -> bool:
    """A run that diverged, collided or produced non-finite values is not OK."""
    return not metrics["diverged"] and metrics["collisions"] == 0 and metrics["finite"]


def _mean_metrics(per_seed: list[dict]) -> dict:
    """Mean of the numeric metrics over seeds (nested dicts averaged field by field)."""
    out = dict(per_seed[0])

    def avg(key_path):
        vals = []
        for m in per_seed:
            v = m
            for k in key_path:
                v = v[k]
            vals.append(v)
        return vals

    for k, v in per_seed[0].items():
        if isinstance(v, bool):
            out[k] = any(m[k] for m in per_seed) if k in ("diverged",) else all(m[k] for m in per_seed)
        elif isinstance(v, (int, float)) and k not in ("seed", "horizon"):
            vals = np.array(avg([k]), float)
            out[k] = float(np.mean(vals)) if isinstance(v, float) else int(np.sum(vals))
        elif isinstance(v, dict) and all(isinstance(x, (int, float)) for x in v.values()):
            out[k] = {kk: float(np.mean(avg([k, kk]))) for kk in v}
    return out


def compare(scenario, plan: Plan, *, plant: str, settings: CycleSettings, seeds: int = 1,
            controllers=("nl", "lpv", "lti"), out: Path, quiet: bool = False) -> tuple[dict, dict[str, RunResult]]:
    """All trackers on one plan; writes comparison.json and the paper's figures.

    Returns the comparison document and each tracker's run of the first seed.
    """
    results: dict[str, dict] = {}
    first_runs: dict[str, RunResult] = {}
    for c in controllers:
        per_seed = []
        for k in range(seeds):
            s = replace(settings, seed=settings.seed + k)
            if not quiet:
                say(f"{controller_label(c)} seed {s.seed} ({k + 1}/{seeds}) ...")
            r, m = run_cycle(scenario, plan, controller=c, plant=plant, settings=s, quiet=True)
            per_seed.append(m)
            if k == 0:
                first_runs[c] = r
        if seeds > 1:
            agg = _mean_metrics(per_seed)
            agg["per_seed"] = per_seed
            agg["std_abs_tracking_error_m"] = float(np.std([m["mean_abs_tracking_error_m"] for m in per_seed]))
            results[c] = agg
        else:
            results[c] = per_seed[0]
    doc = {
        "plant": plant,
        "scenario": scenario.name,
        "formulation": settings.mpc.formulation,
        "horizon": settings.mpc.horizon,
        "lateral_offset_m": settings.lateral_offset,
        "seeds": seeds,
        "plan_articulation_margin_rad": plan.articulation_margin,
        "results": results,
        "paper": dict(PAPER_TABLE3),
        "manifest": manifest(scenario, settings),
    }
    (out / "comparison.json").write_text(json.dumps(doc, indent=1))
    plan.save(out / "plan.json")
    tracking_figure(plan, first_runs, scenario).savefig(out / "fig5_tracking.png", dpi=110)
    angles_figure(plan, first_runs).savefig(out / "fig6_angles.png", dpi=110)
    if "lpv" in first_runs:
        commands_figure(first_runs["lpv"], plan).savefig(out / "fig7_lpv_commands.png", dpi=110)
    return doc, first_runs


def table3(doc: dict) -> str:
    """The paper's Table 3 with our numbers beside it."""
    lines = [
        (f"Mean absolute tracking error (m), {doc['plant']} plant, scenario '{doc['scenario']}', "
         f"formulation {doc['formulation']}, N = {doc['horizon']}, offset {doc['lateral_offset_m']:+g} m, "
         f"{doc['seeds']} seed(s)"),
        f"{'controller':<10} {'ours':>16} {'paper':>7} {'max (m)':>8} {'failures':>8} {'v sign chg':>10} {'median step':>12}",
    ]
    for c, m in doc["results"].items():
        ours = f"{m['mean_abs_tracking_error_m']:.3f}"
        if "std_abs_tracking_error_m" in m:
            ours += f" +- {m['std_abs_tracking_error_m']:.3f}"
        lines.append(
            f"{controller_label(c):<10} {ours:>16} {doc['paper'][c]:>7.3f} {m['max_tracking_error_m']:>8.3f} "
            f"{m['solver_failures']:>8} {m['speed_sign_changes']:>10} {m['solve_time_s']['median'] * 1e3:>9.2f} ms"
        )
    return "\n".join(lines)


def export_diagram(scenario, plan: Plan, *, controller: str, plant: str, settings: CycleSettings, out: Path) -> list[Path]:
    """Graphviz of the loading-cycle diagram; .svg too when `dot` is installed."""
    diagram, _ = build_loading_cycle(scenario, plan, controller=controller, plant=plant, settings=settings)
    stem = out / f"loading_cycle_{controller}_{plant}"
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(diagram.GetGraphvizString(max_depth=2))
    paths = [dot_path]
    dot = shutil.which("dot")
    if dot:
        subprocess.run([dot, "-Tsvg", str(dot_path), "-o", str(stem.with_suffix(".svg"))], check=True)
        paths.append(stem.with_suffix(".svg"))
    else:
        say("note: Graphviz's `dot` is not installed, so only the .dot file was written "
            "(install graphviz, e.g. `apt-get install graphviz`, for .svg)")
    return paths


def burden(scenario, plan: Plan, *, plant: str, settings: CycleSettings, horizons, controllers=("lpv", "lti", "nl"),
           out: Path, quiet: bool = False, repeats: int = 1) -> dict:
    """Per-step cost of each tracker's update vs the horizon (paper Fig. 8); one plan reused.

    Controllers are interleaved within each horizon and repetition, so that a slow drift of
    the machine's speed (large on shared VMs) biases no controller against another; the step
    times of all repetitions are pooled. ``repeat_medians_s`` keeps each repetition's median,
    to show how much the machine moved between them.
    """
    doc = {"plant": plant, "scenario": scenario.name, "horizons": [int(h) for h in horizons],
           "repeats": int(repeats), "controllers": {c: {} for c in controllers}}
    pooled = {(c, int(N)): ([], [], []) for c in controllers for N in horizons}
    for N in horizons:
        for r in range(repeats):
            for c in controllers:
                s = replace(settings, mpc=replace(settings.mpc, horizon=int(N)))
                if not quiet:
                    say(f"{controller_label(c)}, N = {N}" + (f", repetition {r + 1}/{repeats}" if repeats > 1 else "") + " ...")
                result, m = run_cycle(scenario, plan, controller=c, plant=plant, settings=s, quiet=True)
                pooled[(c, int(N))][0].extend(result.step_times)
                pooled[(c, int(N))][1].append(m)
                pooled[(c, int(N))][2].append(float(np.median(result.step_times)))
    for (c, N), (t, ms, repeat_medians) in pooled.items():
        t = np.asarray(t)
        doc["controllers"][c][str(N)] = {
            "median_s": float(np.median(t)),
            "p5_s": float(np.percentile(t, 5)),
            "p95_s": float(np.percentile(t, 95)),
            "max_s": float(np.max(t)),
            "mean_s": float(np.mean(t)),
            "repeat_medians_s": repeat_medians,
            "steps": len(t),
            "solver_failures": int(sum(m["solver_failures"] for m in ms)),
            "mean_abs_tracking_error_m": float(np.mean([m["mean_abs_tracking_error_m"] for m in ms])),
        }
    doc["manifest"] = manifest(scenario, settings)
    (out / "burden.json").write_text(json.dumps(doc, indent=1))
    burden_figure(doc).savefig(out / "burden.png", dpi=110)
    return doc


def burden_table(doc: dict) -> str:
    hs = doc["horizons"]
    lines = [f"per-step time of the tracker update, median [p5, p95] in ms ({doc['plant']} plant)",
             f"{'N':>4} " + " ".join(f"{controller_label(c):>22}" for c in doc["controllers"]) + "   LPV/LTI"]
    for h in hs:
        cells = []
        for d in doc["controllers"].values():
            e = d[str(h)]
            cells.append(f"{e['median_s'] * 1e3:7.2f} [{e['p5_s'] * 1e3:5.2f},{e['p95_s'] * 1e3:6.2f}]")
        ratio = ""
        if "lpv" in doc["controllers"] and "lti" in doc["controllers"]:
            ratio = f"{doc['controllers']['lpv'][str(h)]['median_s'] / doc['controllers']['lti'][str(h)]['median_s']:8.2f}"
        lines.append(f"{h:>4} " + " ".join(f"{x:>22}" for x in cells) + ratio)
    return "\n".join(lines)
