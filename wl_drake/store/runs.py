"""A run's folder as ``wl-drake run`` writes it and ``wl-drake plot`` reads it back: ``log.csv``,
``result.npz`` (every array of the :class:`~wl_drake.sim.RunResult`), the ``manifest`` embedded in
``metrics.json``, and the checked reading of the folder (:func:`load_run`).

A file that is not what it should be (corrupt, truncated, pickled, other arrays, another run's)
is a one-line :class:`~wl_drake.errors.UserError` naming it.
"""

from __future__ import annotations

import csv
import json
import platform
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from wl_drake.control import tracker_names
from wl_drake.errors import UserError
from wl_drake.planning import Plan, load_plan
from wl_drake.sim import CycleSettings, RunResult
from wl_drake.site import read_text
from wl_drake.store.outputs import drake_version
from wl_drake.version import __version__

LOG_COLUMNS = ("t", "x_r", "y_r", "theta", "gamma", "v_cmd", "gdot_cmd", "x_r_ref", "y_r_ref", "theta_ref", "gamma_ref")
RUN_FILES = ("metrics.json", "plan.json", "result.npz")
"""The files of a run folder that ``wl-drake plot`` reads."""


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


def write_log_csv(result: RunResult, path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOG_COLUMNS)
        for row in np.column_stack([result.t, result.x, result.u_cmd, result.x_ref]):
            w.writerow([f"{v:.6g}" for v in row])


def save_result(result: RunResult, path: Path) -> None:
    """All arrays of a run (for `wl-drake plot`)."""
    np.savez_compressed(
        path,
        **{
            k: (np.asarray(v) if not isinstance(v, list) else np.array(v, dtype=str)) for k, v in asdict(result).items()
        },
    )


_RESULT_SHAPES = {
    "t": ("K",),
    "x": ("K", 4),
    "speed": ("K",),
    "u_cmd": ("K", 2),
    "x_ref": ("K", 4),
    "step_times": ("S",),
    "step_success": ("S",),
    "step_status": ("S",),
    "step_injected": ("S",),
    "step_t": ("S",),
    "step_u": ("S", 2),
    "wall_time_s": (),
    "sim_time_s": (),
}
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
        raise UserError(
            f"{path}: not a metrics.json of `wl-drake run` (invalid JSON: {e.msg}, line {e.lineno})"
        ) from None
    if not isinstance(doc, dict):
        raise UserError(f"{path}: not a metrics.json of `wl-drake run` (a JSON {type(doc).__name__}, not an object)")
    if doc.get("controller") not in tracker_names():
        raise UserError(
            f"{path}: controller: not an installed tracker: {doc.get('controller')!r}; "
            f"installed trackers: {', '.join(tracker_names())}"
        )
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
        raise UserError(
            f"{run.folder}: the run was made on site '{run.plan.scenario}' (sha256 {planned[:12]}...), "
            f"not on '{scenario.name}' (sha256 {here[:12]}...); pass the run's site with --scenario"
        )
    recorded = (run.metrics.get("manifest") or {}).get("scenario_sha256", planned)
    if recorded != planned:
        raise UserError(
            f"{run.folder}: metrics.json (site sha256 {str(recorded)[:12]}...) and plan.json "
            f"(sha256 {planned[:12]}...) are of different runs"
        )
    load_plan(run.folder / "plan.json", scenario)
