"""``wl-drake burden``: the per-step cost of each tracker's update vs the horizon (the paper's Fig. 8)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from wl_drake import strict_json
from wl_drake.analysis.jobs import run_cycle, say
from wl_drake.analysis.limits import MAX_REPEATS
from wl_drake.analysis.metrics import NULL_REASONS as METRIC_NULL_REASONS
from wl_drake.analysis.report import burden_figure
from wl_drake.control import checked_trackers, controller_label
from wl_drake.errors import UserError
from wl_drake.planning import Plan
from wl_drake.sim import CycleSettings
from wl_drake.store import manifest


def burden_inputs(settings: CycleSettings, horizons, controllers, repeats: int) -> tuple[list[int], list[str]]:
    """Check a burden study's values before any work; returns the horizons and controllers
    without repeats. Each horizon must be a valid ``mpc.horizon`` (UserError naming the option)."""
    horizons = list(dict.fromkeys(horizons))
    controllers = list(dict.fromkeys(controllers))
    if not horizons:
        raise UserError("--horizons: give at least one horizon")
    for N in horizons:
        try:
            replace(settings.mpc, horizon=N).validate()
        except ValueError as e:
            raise UserError(f"--horizons: {str(e).removeprefix('horizon: ')}") from None
    controllers = checked_trackers(controllers)
    if not (isinstance(repeats, int) and 1 <= repeats <= MAX_REPEATS):
        raise UserError(f"--repeats: must be an integer in [1, {MAX_REPEATS}], got {repeats!r}")
    return [int(N) for N in horizons], controllers


def burden(
    scenario,
    plan: Plan,
    *,
    plant: str,
    settings: CycleSettings,
    horizons,
    controllers=("lpv", "lti", "nl"),
    out: Path,
    quiet: bool = False,
    repeats: int = 1,
) -> dict:
    """Per-step cost of each tracker's update vs the horizon (paper Fig. 8); one plan reused.

    Each horizon replaces ``settings.mpc.horizon``. Controllers are interleaved within each
    horizon and repetition, so that a slow drift of the machine's speed (large on shared VMs)
    biases no controller against another; the step times of all repetitions are pooled.
    ``repeat_medians_s`` keeps each repetition's median, to show how much the machine moved
    between them.
    """
    horizons, controllers = burden_inputs(settings, horizons, controllers, repeats)
    doc = {
        "plant": plant,
        "scenario": scenario.name,
        "horizons": horizons,
        "repeats": int(repeats),
        "controllers": {c: {} for c in controllers},
    }
    pooled = {(c, N): ([], [], []) for c in controllers for N in horizons}
    for N in horizons:
        for r in range(repeats):
            for c in controllers:
                s = replace(settings, mpc=replace(settings.mpc, horizon=N))
                if not quiet:
                    repetition = f", repetition {r + 1}/{repeats}" if repeats > 1 else ""
                    say(f"{controller_label(c)}, N = {N}{repetition} ...")
                result, m = run_cycle(scenario, plan, controller=c, plant=plant, settings=s, quiet=True)
                pooled[(c, N)][0].extend(result.step_times)
                pooled[(c, N)][1].append(m)
                pooled[(c, N)][2].append(float(np.median(result.step_times)))
    for (c, N), (t, ms, repeat_medians) in pooled.items():
        t = np.asarray(t)
        doc["controllers"][c][str(N)] = strict_json.with_null_reasons(
            {
                "median_s": float(np.median(t)),
                "p5_s": float(np.percentile(t, 5)),
                "p95_s": float(np.percentile(t, 95)),
                "max_s": float(np.max(t)),
                "mean_s": float(np.mean(t)),
                "repeat_medians_s": repeat_medians,
                "steps": len(t),
                "solver_failures": int(sum(m["solver_failures"] for m in ms)),
                "mean_abs_tracking_error_m": float(np.mean([m["mean_abs_tracking_error_m"] for m in ms])),
            },
            METRIC_NULL_REASONS,
        )
    doc["manifest"] = manifest(scenario, settings)
    strict_json.write_json(out / "burden.json", doc)
    burden_figure(doc).savefig(out / "burden.png", dpi=110)
    return doc


def burden_table(doc: dict) -> str:
    """Median [p5, p95] step time per tracker and horizon; the LPV/LTI ratio when both ran."""
    ratio = "lpv" in doc["controllers"] and "lti" in doc["controllers"]
    lines = [
        f"per-step time of the tracker update, median [p5, p95] in ms ({doc['plant']} plant)",
        f"{'N':>4} "
        + " ".join(f"{controller_label(c):>22}" for c in doc["controllers"])
        + ("   LPV/LTI" if ratio else ""),
    ]
    for h in doc["horizons"]:
        cells = []
        for d in doc["controllers"].values():
            e = d[str(h)]
            cells.append(f"{e['median_s'] * 1e3:7.2f} [{e['p5_s'] * 1e3:5.2f},{e['p95_s'] * 1e3:6.2f}]")
        line = f"{h:>4} " + " ".join(f"{x:>22}" for x in cells)
        if ratio:
            lpv, lti = doc["controllers"]["lpv"][str(h)], doc["controllers"]["lti"][str(h)]
            line += f"{lpv['median_s'] / lti['median_s']:10.2f}"
        lines.append(line)
    return "\n".join(lines)
