"""A working shift's files (``wl-drake operate``): ``cycles.csv`` one typed row per cycle, ``paths.csv``
the driven paths, ``shift.json`` the summary and ``shift_state.pkl`` what ``--resume`` continues from;
the folder's manifest says kind ``shift``.

``cycles.csv`` and ``paths.csv`` are appended one cycle at a time; a shift killed between booking a
row and saving its state re-runs that cycle, so ``--resume`` first cuts them back to the saved
state's cycles (:func:`truncate`).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from wl_drake.errors import UserError
from wl_drake.store.outputs import read_manifest
from wl_drake.store.typed_csv import CsvSchema

CYCLES_NAME, SUMMARY_NAME, STATE_NAME, PATHS_NAME = "cycles.csv", "shift.json", "shift_state.pkl", "paths.csv"
PATH_PERIOD_S = 0.5
"""Rate of the driven paths kept for the shift figure (s)."""
SHIFT_KIND = "shift"
"""The manifest's ``kind`` of a shift's folder."""

COLUMNS = (
    "cycle",
    "status",
    "t_start_s",
    "cycle_time_s",
    "fill_s",
    "haul_s",
    "lift_s",
    "boom_wait_s",
    "dump_s",
    "return_s",
    "lower_s",
    "lower_wait_s",
    "N0",
    "N1",
    "truck_x",
    "truck_y",
    "truck_yaw",
    "start_x",
    "start_y",
    "start_theta",
    "start_gamma",
    "mean_error_m",
    "mean_error_half0_m",
    "mean_error_half1_m",
    "max_error_m",
    "speed_command_variation_ratio",
    "speed_sign_changes",
    "direction_changes",
    "articulation_rate_limit_share",
    "rms_jerk_m_s3",
    "min_clearance_m",
    "min_frame_clearance_m",
    "collisions",
    "bucket_penetration_m",
    "safe_stops",
    "replans",
    "replan_failures",
    "solver_failures",
    "payload_t",
    "fill_factor",
    "min_tipping_margin",
    "traction_work_kj",
    "braking_work_kj",
    "lift_work_kj",
    "unloading_position_error_m",
    "recovery",
    "recovery_distance_m",
    "recovery_s",
    "recovery_min_frame_clearance_m",
    "recovery_reason",
    "skip_reason",
    "confirmed_unreachable",
    "planning_attempts",
    "plan_retried",
    "plan_latency_s",
    "plan_wait_s",
    "planning_wall_s",
    "plan_blocked_wall_s",
    "tracking_wall_s",
    "replan_wall_s",
    "rss_mb",
)
"""Columns of ``cycles.csv`` in order. The cycle's phases (issue 29, :class:`~wl_drake.model.work_cycle.CyclePhases`):
``cycle_time_s`` = fill + haul + boom wait + dump + return + lower wait, the lift and the lowering
running during the haul and the return. ``recovery``: the return to the pile after a cycle that
ended short of it (:mod:`wl_drake.sim.shift.recovery`; empty when none, else done, stopped or failed),
its time in ``cycle_time_s``, its collisions in ``collisions``."""
RUN_METRIC_COLUMNS = COLUMNS[COLUMNS.index("speed_command_variation_ratio") : COLUMNS.index("collisions") + 1] + (
    "solver_failures",
    "replan_failures",
)
"""The columns a cycle's row copies from the run's metrics (``compute_metrics``) under the same name."""
WALL_COLUMNS = ("planning_wall_s", "plan_blocked_wall_s", "tracking_wall_s", "replan_wall_s", "rss_mb")
"""The columns that depend on the machine the shift ran on, not on the shift (a resumed shift's differ)."""
_STR = {"status", "bucket_penetration_m", "skip_reason", "recovery", "recovery_reason"}
_BOOL = {"confirmed_unreachable", "plan_retried"}
_INT = {
    "cycle",
    "N0",
    "N1",
    "speed_sign_changes",
    "direction_changes",
    "collisions",
    "safe_stops",
    "replans",
    "replan_failures",
    "solver_failures",
    "planning_attempts",
}

SCHEMA = CsvSchema("cycles.csv", COLUMNS, strings=frozenset(_STR), bools=frozenset(_BOOL), ints=frozenset(_INT))
"""``cycles.csv``'s types: floats round-trip exactly, so a resumed shift's rows compare exactly."""


def write_row(path: Path, row: dict) -> None:
    """Append ``row`` to ``cycles.csv`` (the header first when the file is new), flushed to disk."""
    SCHEMA.append(path, row)


def read_rows(path: Path) -> list[dict]:
    """The rows of ``cycles.csv``, typed; a partial last line (a killed shift) is dropped."""
    return SCHEMA.read(path)


def check_shift_folder(out: Path, resume: bool) -> None:
    """A new shift needs a folder without one; ``--resume`` needs a shift's folder (its manifest's kind
    ``shift``, or, written before shifts had one, no manifest) with its saved state."""
    out = Path(out)
    manifest = read_manifest(out)
    is_shift = manifest is not None and manifest.get("kind") == SHIFT_KIND
    if resume and not (out / STATE_NAME).is_file():
        raise UserError(f"--resume: {out} holds no shift to resume (no {STATE_NAME})")
    if resume and manifest is not None and not is_shift:
        raise UserError(
            f"--resume: {out} holds no shift to resume (its manifest.json is of another command's "
            f"files: {' '.join(manifest.get('command_line', [])[:2]) or 'unknown'})"
        )
    if not resume and (is_shift or (out / CYCLES_NAME).exists()):
        raise UserError(
            f"--out {out} already holds a shift ({CYCLES_NAME}): pass --resume to continue it, or choose another folder"
        )


def append_path(path: Path, k: int, result) -> None:
    """The cycle's driven pose at :data:`PATH_PERIOD_S`, for the shift figure and its replay."""
    stride = max(1, int(round(PATH_PERIOD_S / max(np.median(np.diff(result.t)), 1e-9)))) if len(result.t) > 1 else 1
    new = not path.exists()
    with open(path, "a", encoding="utf-8") as f:
        if new:
            f.write("cycle,t,x,y,theta,gamma\n")
        for ti, xi in zip(result.t[::stride], result.x[::stride]):
            f.write(",".join([str(k), *(repr(float(v)) for v in (ti, *xi))]) + "\n")


def read_paths(path: Path) -> dict[int, np.ndarray]:
    """cycle -> (K, 5) [t, x, y, theta, gamma] of ``paths.csv``."""
    out: dict[int, list] = {}
    if not path.exists():
        return {}
    with open(path, encoding="utf-8") as f:
        for row in csv.DictReader(f):
            out.setdefault(int(row["cycle"]), []).append([float(row[k]) for k in ("t", "x", "y", "theta", "gamma")])
    return {k: np.asarray(v) for k, v in out.items()}


def truncate(out: Path, next_cycle: int) -> None:
    """Drop the rows (and path samples) of cycles after the last saved one: a shift killed between
    booking a row and saving its state re-runs that cycle."""
    rows = read_rows(out / CYCLES_NAME) if (out / CYCLES_NAME).exists() else []
    if len(rows) > next_cycle:
        (out / CYCLES_NAME).unlink()
        for r in rows[:next_cycle]:
            write_row(out / CYCLES_NAME, r)
    paths = out / PATHS_NAME
    if paths.exists():
        lines = paths.read_text().splitlines()
        keep = [lines[0]] + [ln for ln in lines[1:] if int(ln.split(",", 1)[0]) < next_cycle]
        paths.write_text("\n".join(keep) + "\n")
