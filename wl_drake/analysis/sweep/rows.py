"""One row of ``sweep.csv`` per (controller, run): running a task, the CSV log, the summary.

``status`` is the run's (``completed``, ``safe_stopped``, ``diverged``, ``collided``: by the machine's outline)
or ``crashed``; a crashed run's ``error`` holds the exception text. ``collisions`` counts the logged samples in
collision by the outline, ``min_frame_clearance_m`` is its frames' smallest clearance, ``end_clearance_m`` the
kept-out parts' clearance where the machine rests at the end (a stopped machine: where it stopped), ``bucket_penetration_m``
the bucket's deepest reach into each obstacle (``name=metres`` joined by ``;``), ``min_clearance_m`` the
three axle points' (the paper's point model). The summary gives per controller: runs, crashed, diverged,
collided, summed solver failures and collision samples, and the mean, p95 and worst of the
per-run tracking errors.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from wl_drake.analysis.jobs import run_cycle
from wl_drake.analysis.metrics import STATUSES as RUN_STATUSES
from wl_drake.analysis.metrics import penetration_text
from wl_drake.analysis.sweep.draws import Draw
from wl_drake.control import controller_label
from wl_drake.errors import raise_if_interrupted
from wl_drake.planning import Plan
from wl_drake.sim import CycleSettings
from wl_drake.store.typed_csv import CsvSchema, TableWriter

DRAW_COLUMNS = (
    "lateral_offset_m",
    "heading_offset_rad",
    "payload_mass_kg",
    "traction_time_constant_s",
    "steering_time_constant_s",
    "seed",
)
METRIC_COLUMNS = (
    "mean_abs_tracking_error_m",
    "max_tracking_error_m",
    "mean_abs_tracking_error_front_m",
    "max_tracking_error_front_m",
    "unloading_position_error_m",
    "loading_position_error_m",
    "solver_failures",
    "injected_failures",
    "sensor_dropouts",
    "collisions",
    "min_frame_clearance_m",
    "end_clearance_m",
    "bucket_penetration_m",
    "min_clearance_m",
    "safe_stop_count",
    "replan_count",
    "replan_failures",
    "finite",
    "diverged",
    "median_step_time_s",
    "p95_step_time_s",
    "wall_time_s",
)
COLUMNS = ("controller", "run", *DRAW_COLUMNS, "status", *METRIC_COLUMNS, "error")
"""Columns of ``sweep.csv`` in order."""

_INT_COLUMNS = {
    "run",
    "seed",
    "solver_failures",
    "injected_failures",
    "sensor_dropouts",
    "collisions",
    "safe_stop_count",
    "replan_count",
    "replan_failures",
}
_BOOL_COLUMNS = {"finite", "diverged"}
_STR_COLUMNS = {"controller", "status", "bucket_penetration_m", "error"}

STATUSES = (*RUN_STATUSES, "crashed")


@dataclass(frozen=True)
class RunTask:
    """One closed loop of the sweep: a controller on run ``draw.run``'s conditions."""

    controller: str
    plant: str
    draw: Draw
    settings: CycleSettings
    """Base settings; the draw is applied in the worker."""


def _one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _draw_fields(draw: Draw) -> dict:
    d = asdict(draw)
    d.pop("run")
    return d


def crashed_row(task: RunTask, error: str) -> dict:
    """The row of a run that raised (in the worker, or lost with its worker)."""
    row = dict.fromkeys(COLUMNS, "")
    row.update(
        controller=task.controller,
        run=task.draw.run,
        status="crashed",
        error=_one_line(error),
        **_draw_fields(task.draw),
    )
    return row


def run_task(task: RunTask, scenario, plan: Plan) -> dict:
    """Run one closed loop; returns its ``sweep.csv`` row. Never raises: an exception is a
    ``crashed`` row carrying the error text, so one bad run cannot abort the sweep.

    A module-level function, so that it pickles for the Dask workers.
    """
    try:
        _, m = run_cycle(
            scenario,
            plan,
            controller=task.controller,
            plant=task.plant,
            settings=task.draw.settings(task.settings),
            quiet=True,
        )
    except Exception as e:  # noqa: BLE001 - recorded in the row, by design
        raise_if_interrupted()  # a serial sweep's interrupt ends the sweep, not the run
        return crashed_row(task, f"{type(e).__name__}: {e}")
    status = m["status"]
    row = dict.fromkeys(COLUMNS, "")
    row.update(controller=task.controller, run=task.draw.run, status=status, **_draw_fields(task.draw))
    for c in METRIC_COLUMNS:
        if c in m:
            row[c] = m[c]
    row["unloading_position_error_m"] = m["pose_error_at_unloading"]["position_m"]
    row["loading_position_error_m"] = m["pose_error_at_loading"]["position_m"]
    row["bucket_penetration_m"] = penetration_text(m["bucket_penetration_m"])
    row["median_step_time_s"] = m["solve_time_s"]["median"]
    row["p95_step_time_s"] = m["solve_time_s"]["p95"]
    return row


SCHEMA = CsvSchema(
    "sweep.csv", COLUMNS, strings=frozenset(_STR_COLUMNS), bools=frozenset(_BOOL_COLUMNS), ints=frozenset(_INT_COLUMNS)
)
"""``sweep.csv``'s types: the draws read back exactly, so ``--resume`` can check them."""


class CsvLog(TableWriter):
    """``sweep.csv``, appended one flushed row at a time."""

    def __init__(self, path: Path):
        super().__init__(SCHEMA, path)


def read_rows(path: Path, *, repair: bool = False) -> list[dict]:
    """Rows of ``sweep.csv`` with typed values.

    A sweep killed mid-write can leave a partial last line; ``repair=True`` cuts it off
    (before appending to the file), otherwise it is ignored.
    """
    return SCHEMA.read(path, repair=repair)


def _stats(values: list[float]) -> dict:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    if len(v) == 0:
        return {"mean": None, "p95": None, "worst": None, "count": 0}
    return {
        "mean": float(np.mean(v)),
        "p95": float(np.percentile(v, 95)),
        "worst": float(np.max(v)),
        "count": int(len(v)),
    }


def _controllers(rows: list[dict], order=()) -> list[str]:
    """``order`` first, then any other controller in the order it first appears in ``rows``."""
    present = dict.fromkeys(r["controller"] for r in rows)
    return [c for c in order if c in present] + [c for c in present if c not in order]


def summarize(rows: list[dict], order=()) -> dict:
    """Per-controller summary of the rows (controllers in ``order``, then as they appear)."""
    out: dict[str, dict] = {}
    for c in _controllers(rows, order):
        rs = [r for r in rows if r["controller"] == c]
        done = [r for r in rs if r["status"] != "crashed"]
        out[c] = {
            "runs": len(rs),
            "finished": len(done),
            "crashed": len(rs) - len(done),
            # sweeps before the run statuses wrote "ok" for a completed run
            "completed": sum(r["status"] in ("completed", "ok") for r in rs),
            "safe_stopped": sum(r["status"] == "safe_stopped" for r in rs),
            "diverged": sum(r["status"] == "diverged" for r in rs),
            "collided": sum(r["status"] == "collided" for r in rs),
            "non_finite": sum(r["finite"] is False for r in done),
            "solver_failures": int(sum(r["solver_failures"] or 0 for r in done)),
            "runs_with_solver_failures": sum((r["solver_failures"] or 0) > 0 for r in done),
            "injected_failures": int(sum(r["injected_failures"] or 0 for r in done)),
            "collision_samples": int(sum(r["collisions"] or 0 for r in done)),
            "mean_abs_tracking_error_m": _stats([r["mean_abs_tracking_error_m"] for r in done]),
            "max_tracking_error_m": _stats([r["max_tracking_error_m"] for r in done]),
            "wall_time_s": _stats([r["wall_time_s"] for r in done]),
            "replans": _stats([r.get("replan_count") or 0 for r in done]),
            "runs_with_at_most_4_replans": sum((r.get("replan_count") or 0) <= 4 for r in done),
            "replan_failures": int(sum(r.get("replan_failures") or 0 for r in done)),
            # Where the stopped machines rest, by the outline (None when none stopped or no obstacle).
            "stopped_min_end_clearance_m": min(
                (
                    r["end_clearance_m"]
                    for r in done
                    if r["status"] == "safe_stopped"
                    and (v := r.get("end_clearance_m")) is not None
                    and math.isfinite(v)
                ),
                default=None,
            ),
            "crash_errors": sorted({r["error"] for r in rs if r["status"] == "crashed"})[:10],
        }
    return out


def summary_table(doc: dict) -> str:
    """The summary as a text table."""
    lines = [
        f"sweep of {doc['n']} runs per controller, {doc['plant']} plant, scenario '{doc['scenario']}', "
        f"seed {doc['seed']}",
        f"{'controller':<10} {'runs':>5} {'completed':>9} {'stopped':>7} {'crashed':>7} {'diverged':>8} "
        f"{'collided':>8} {'solver fail':>11} "
        f"{'mean |e|':>9} {'p95 |e|':>8} {'worst |e|':>9} {'p95 max':>8} {'worst max':>9}",
    ]

    def f(x):
        return f"{x:.3f}" if x is not None else "-"

    for c, s in doc["controllers"].items():
        e, m = s["mean_abs_tracking_error_m"], s["max_tracking_error_m"]
        lines.append(
            f"{controller_label(c):<10} {s['runs']:>5} {s.get('completed', 0):>9} "
            f"{s.get('safe_stopped', 0):>7} {s['crashed']:>7} {s['diverged']:>8} "
            f"{s['collided']:>8} {s['solver_failures']:>11} {f(e['mean']):>9} {f(e['p95']):>8} "
            f"{f(e['worst']):>9} {f(m['p95']):>8} {f(m['worst']):>9}"
        )
    return "\n".join(lines)
