"""Monte Carlo sweeps of the loading cycle: many closed loops under random conditions.

Each run ``i`` draws, uniformly and independently,

* the initial lateral offset of the rear axle (``+-1 m``) and heading offset (``+-0.1 rad``),
* the payload mass (nominal ``+-30 %``),
* the actuator lags (nominal ``+-50 %``): the drivetrain's ``traction_time_constant`` and the
  articulation's ``steering.time_constant``,
* the disturbance / noise / fault seed,

from ``numpy.random.default_rng(seed)`` up front, as row ``i`` of one table of uniforms. Row
``i`` of the table does not depend on ``n`` (the generator fills the table row after row),
so run ``i``'s draw is the same for every controller, on resume and when a sweep is extended
to more runs. The payload and the lags act on the high-fidelity plant only; the kinematic
plant has neither (its runs vary the offsets and the fault seed).

Output in the sweep directory:

``sweep.csv``
    one row per (controller, run): the draw and the run's metrics, appended and flushed as
    runs finish (``status`` is ``ok``, ``diverged``, ``collided`` or ``crashed``; a crashed
    run's ``error`` holds the exception text).
``summary.json``
    per controller: runs, crashed, diverged, collided, summed solver failures and collision
    samples, and the mean, p95 and worst of the per-run tracking errors.
``sweep.png``
    empirical CDFs of the per-run mean and max tracking errors, one line per controller.
``sweep_config.json``, ``plan.json``
    what fixes the draws and the runs (seed, n, ranges, plant, settings, scenario and plan
    hashes), checked by ``--resume``, and the plan every run tracked.

Parallel through ``dask.distributed``: a local cluster of one single-threaded worker process
per core, or an existing scheduler. The plan is made once in the client and scattered to
the workers; each task (:func:`run_task`, a module-level function so that it pickles) builds
its own diagram. ``workers=0`` runs serially in this process.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from wl_drake import __version__
from wl_drake.control import CONTROLLERS
from wl_drake.errors import UserError
from wl_drake.planning import Plan, load_plan
from wl_drake.sim import PLANTS, CycleSettings

CSV_NAME = "sweep.csv"
SUMMARY_NAME = "summary.json"
CONFIG_NAME = "sweep_config.json"
FIGURE_NAME = "sweep.png"
PLAN_NAME = "plan.json"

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
    "min_clearance_m",
    "finite",
    "diverged",
    "median_step_time_s",
    "p95_step_time_s",
    "wall_time_s",
)
COLUMNS = ("controller", "run", *DRAW_COLUMNS, "status", *METRIC_COLUMNS, "error")
"""Columns of ``sweep.csv`` in order."""

_INT_COLUMNS = {"run", "seed", "solver_failures", "injected_failures", "sensor_dropouts", "collisions"}
_BOOL_COLUMNS = {"finite", "diverged"}
_STR_COLUMNS = {"controller", "status", "error"}

STATUSES = ("ok", "diverged", "collided", "crashed")
_SEED_LIMIT = 2**31 - 1
"""Disturbance seeds are drawn in [0, 2^31 - 1) (the plant's noise generator takes any
non-negative int; a 31-bit range keeps them readable)."""


@dataclass(frozen=True)
class SweepRanges:
    """Half-widths of the uniform draws around the nominal values."""

    lateral_offset_m: float = 1.0
    """Initial lateral offset of the rear axle, uniform in [-a, a] (m), + to the left."""
    heading_offset_rad: float = 0.1
    """Initial heading offset, uniform in [-a, a] (rad)."""
    payload_fraction: float = 0.3
    """Payload mass = nominal (1 + a U[-1, 1]) (dimensionless)."""
    lag_fraction: float = 0.5
    """Each actuator time constant = nominal (1 + a U[-1, 1]), drawn independently."""

    def __post_init__(self) -> None:
        for name in ("lateral_offset_m", "heading_offset_rad", "payload_fraction", "lag_fraction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        for name in ("payload_fraction", "lag_fraction"):
            if getattr(self, name) >= 1.0:
                raise ValueError(f"{name}: must be < 1 (a mass or time constant must stay > 0)")


@dataclass(frozen=True)
class Draw:
    """The random conditions of run ``run`` (the same for every controller)."""

    run: int
    lateral_offset_m: float
    heading_offset_rad: float
    payload_mass_kg: float
    traction_time_constant_s: float
    steering_time_constant_s: float
    seed: int
    """Disturbance, measurement-noise and fault-injection seed."""

    def settings(self, base: CycleSettings) -> CycleSettings:
        """``base`` with this draw's offsets, seed and high-fidelity overrides."""
        hf = _deep_merge(base.highfidelity, {
            "mass": {"payload_mass": self.payload_mass_kg},
            "drivetrain": {"traction_time_constant": self.traction_time_constant_s},
            "steering": {"time_constant": self.steering_time_constant_s},
        })
        return replace(base, lateral_offset=self.lateral_offset_m, heading_offset=self.heading_offset_rad,
                       seed=self.seed, highfidelity=hf)


def _deep_merge(base: dict, extra: dict) -> dict:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for k, v in extra.items():
        out[k] = _deep_merge(out.get(k) or {}, v) if isinstance(v, dict) else v
    return out


def nominal_params(base: CycleSettings):
    """The high-fidelity parameters the draws scale (defaults + ``base.highfidelity``)."""
    from wl_drake.plants import HighFidelityParams
    from wl_drake.site import dataclass_from_mapping

    return dataclass_from_mapping(HighFidelityParams, base.highfidelity, "highfidelity")


def draw_runs(n: int, seed: int, *, ranges: SweepRanges = SweepRanges(),
              base: CycleSettings | None = None) -> list[Draw]:
    """The draws of runs ``0 .. n-1``; ``draw_runs(m, seed)[:n] == draw_runs(n, seed)`` for m > n."""
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    nominal = nominal_params(base or CycleSettings())
    rng = np.random.default_rng(seed)
    # One row of 6 uniforms per run, filled row after row: row i is independent of n.
    table = rng.random((n, 6))
    u = 2.0 * table[:, :5] - 1.0
    draws = []
    for i in range(n):
        draws.append(Draw(
            run=i,
            lateral_offset_m=float(ranges.lateral_offset_m * u[i, 0]),
            heading_offset_rad=float(ranges.heading_offset_rad * u[i, 1]),
            payload_mass_kg=float(nominal.mass.payload_mass * (1.0 + ranges.payload_fraction * u[i, 2])),
            traction_time_constant_s=float(
                nominal.drivetrain.traction_time_constant * (1.0 + ranges.lag_fraction * u[i, 3])),
            steering_time_constant_s=float(nominal.steering.time_constant * (1.0 + ranges.lag_fraction * u[i, 4])),
            seed=int(table[i, 5] * _SEED_LIMIT),
        ))
    return draws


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
    row = {c: "" for c in COLUMNS}
    row.update(controller=task.controller, run=task.draw.run, status="crashed", error=_one_line(error),
               **_draw_fields(task.draw))
    return row


def run_task(task: RunTask, scenario, plan: Plan) -> dict:
    """Run one closed loop; returns its ``sweep.csv`` row. Never raises: an exception is a
    ``crashed`` row carrying the error text, so one bad run cannot abort the sweep."""
    from wl_drake.analysis.jobs import run_cycle, run_ok

    try:
        _, m = run_cycle(scenario, plan, controller=task.controller, plant=task.plant,
                         settings=task.draw.settings(task.settings), quiet=True)
    except Exception as e:  # noqa: BLE001 - recorded in the row, by design
        return crashed_row(task, f"{type(e).__name__}: {e}")
    if run_ok(m):
        status = "ok"
    elif m["diverged"]:
        status = "diverged"
    else:
        status = "collided"
    row = {c: "" for c in COLUMNS}
    row.update(controller=task.controller, run=task.draw.run, status=status, **_draw_fields(task.draw))
    for c in METRIC_COLUMNS:
        if c in m:
            row[c] = m[c]
    row["unloading_position_error_m"] = m["pose_error_at_unloading"]["position_m"]
    row["loading_position_error_m"] = m["pose_error_at_loading"]["position_m"]
    row["median_step_time_s"] = m["solve_time_s"]["median"]
    row["p95_step_time_s"] = m["solve_time_s"]["p95"]
    return row


# ---------------------------------------------------------------------------
# sweep.csv
# ---------------------------------------------------------------------------


def _format(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # shortest round-trip text: the draws read back exactly
    return str(value)


def _parse(column: str, text: str):
    if text == "":
        return None
    if column in _STR_COLUMNS:
        return text
    if column in _BOOL_COLUMNS:
        if text not in ("true", "false"):
            raise ValueError(f"{column}: expected true/false, got {text!r}")
        return text == "true"
    if column in _INT_COLUMNS:
        return int(text)
    return float(text)


class CsvLog:
    """``sweep.csv``, appended one flushed row at a time."""

    def __init__(self, path: Path):
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._file = open(path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        if new:
            self._writer.writerow(COLUMNS)
            self._file.flush()

    def write(self, row: dict) -> None:
        self._writer.writerow([_format(row.get(c, "")) for c in COLUMNS])
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_rows(path: Path, *, repair: bool = False) -> list[dict]:
    """Rows of ``sweep.csv`` with typed values.

    A sweep killed mid-write can leave a partial last line; ``repair=True`` cuts it off
    (before appending to the file), otherwise it is ignored.
    """
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read: {e.strerror or e}") from None
    if raw and not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
        if repair:
            with open(path, "r+b") as f:
                f.truncate(len(raw))
    lines = raw.decode("utf-8", errors="replace").splitlines()
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        return []
    if tuple(header) != COLUMNS:
        raise UserError(f"{path}: not a sweep.csv of this version (unexpected header)")
    rows = []
    for k, values in enumerate(reader, start=2):
        if len(values) != len(COLUMNS):
            raise UserError(f"{path}: line {k}: expected {len(COLUMNS)} values, got {len(values)}")
        try:
            rows.append({c: _parse(c, v) for c, v in zip(COLUMNS, values)})
        except ValueError as e:
            raise UserError(f"{path}: line {k}: {e}") from None
    return rows


# ---------------------------------------------------------------------------
# Summary and figure
# ---------------------------------------------------------------------------


def _stats(values: list[float]) -> dict:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    if len(v) == 0:
        return {"mean": None, "p95": None, "worst": None, "count": 0}
    return {"mean": float(np.mean(v)), "p95": float(np.percentile(v, 95)), "worst": float(np.max(v)),
            "count": int(len(v))}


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
            "crash_errors": sorted({r["error"] for r in rs if r["status"] == "crashed"})[:10],
        }
    return out


def sweep_figure(rows: list[dict], *, order=(), fig=None):
    """Empirical CDFs of the per-run mean and max tracking errors, one line per controller.

    Lives here rather than in :mod:`wl_drake.analysis.report.figures` to keep the sweep in one module; it is
    pure all the same (matplotlib's Figure API, no pyplot, returns the figure).
    """
    from matplotlib.figure import Figure

    from wl_drake.analysis.jobs import LABELS
    from wl_drake.analysis.metrics import DIVERGENCE_M

    fig = fig or Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, col, title in zip(axes, ("mean_abs_tracking_error_m", "max_tracking_error_m"),
                              ("per-run mean tracking error", "per-run max tracking error")):
        for c in _controllers(rows, order):
            v = np.sort([r[col] for r in rows if r["controller"] == c and r["status"] != "crashed"
                         and r[col] is not None and math.isfinite(r[col])])
            if len(v) == 0:
                continue
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post",
                    label=f"{LABELS.get(c, c)} (n = {len(v)}, p95 {np.percentile(v, 95):.3f} m)")
        if col == "max_tracking_error_m":
            ax.axvline(DIVERGENCE_M, color="0.4", linestyle="--", linewidth=1.0)
            ax.annotate(f"diverged above {DIVERGENCE_M:g} m", (DIVERGENCE_M, 0.05), xytext=(4, 0),
                        textcoords="offset points", fontsize=8, color="0.3")
        ax.set_xlabel(f"{title.split('per-run ')[1]} (m)")
        ax.set_ylabel("fraction of runs")
        ax.set_title(title)
        ax.set_ylim(0.0, 1.02)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    return fig


# ---------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------


def plan_digest(plan: Plan) -> str:
    """Content hash of a plan (its canonical JSON)."""
    text = json.dumps(plan.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _json_normalize(obj):
    return json.loads(json.dumps(obj, sort_keys=True))


@dataclass
class SweepConfig:
    """What fixes a sweep's draws and runs; ``sweep_config.json``."""

    seed: int
    n: int
    plant: str
    controllers: list[str]
    scenario: str
    scenario_sha256: str
    plan_sha256: str
    ranges: dict = field(default_factory=lambda: asdict(SweepRanges()))
    settings: dict = field(default_factory=dict)
    wl_drake_version: str = __version__

    def check_resume(self, old: dict, where: Path) -> None:
        """Refuse to resume a sweep whose draws or runs would differ."""
        for key in ("seed", "plant", "scenario_sha256", "plan_sha256", "ranges", "settings"):
            if key not in old:
                raise UserError(f"{where}: missing '{key}'; not a sweep_config.json of this version")
            mine = _json_normalize(getattr(self, key))
            if _json_normalize(old[key]) != mine:
                what = {"seed": "--seed", "plant": "--plant", "scenario_sha256": "scenario",
                        "plan_sha256": "plan", "ranges": "draw ranges", "settings": "settings"}[key]
                shown = (f"{old[key]!r} there, {mine!r} now" if key in ("seed", "plant")
                         else "they differ")
                raise UserError(f"--resume: {what} differs from the sweep in {where.parent} ({shown}); "
                                f"resume with the same {what}, or start a new sweep in another --out")


def _validate(controllers, plant: str, n: int, seed: int, workers) -> list[str]:
    if n <= 0:
        raise UserError(f"--n: must be a positive integer, got {n}")
    if seed < 0:
        raise UserError(f"--seed: must be >= 0, got {seed}")
    if plant not in PLANTS:
        raise UserError(f"--plant: must be one of {', '.join(PLANTS)}, got {plant!r}")
    controllers = list(dict.fromkeys(controllers))
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad or not controllers:
        raise UserError(f"--controllers: must be among {', '.join(CONTROLLERS)}, got {', '.join(controllers) or 'none'}")
    if workers is not None and workers < 0:
        raise UserError(f"--workers: must be >= 0, got {workers}")
    return controllers


def _prepare(out: Path, config: SweepConfig, settings: CycleSettings, resume: bool) -> set[tuple[str, int]]:
    """Check the directory against ``resume``; returns the (controller, run) pairs already done."""
    csv_path, cfg_path = out / CSV_NAME, out / CONFIG_NAME
    if not resume:
        if csv_path.exists() or cfg_path.exists():
            raise UserError(f"--out {out}: already holds a sweep ({CSV_NAME} or {CONFIG_NAME}); "
                            f"pass --resume to continue it, or choose another --out")
        return set()
    if not cfg_path.exists():
        raise UserError(f"--resume: {cfg_path} not found; nothing to resume (run without --resume to start)")
    try:
        old = json.loads(cfg_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise UserError(f"--resume: {cfg_path}: unreadable ({e})") from None
    if not isinstance(old, dict):
        raise UserError(f"--resume: {cfg_path}: not a sweep_config.json")
    config.check_resume(old, cfg_path)
    if config.n < int(old.get("n", 0)):
        raise UserError(f"--resume: --n {config.n} is smaller than the n = {old['n']} of the sweep in {out}; "
                        f"pass --n {old['n']} or more")
    config.controllers = list(dict.fromkeys(list(old.get("controllers", [])) + config.controllers))
    rows = read_rows(csv_path, repair=True) if csv_path.exists() else []
    draws = {d.run: d for d in draw_runs(max([r["run"] for r in rows], default=-1) + 1, config.seed,
                                         ranges=SweepRanges(**config.ranges), base=settings)}
    for r in rows:
        d = draws[r["run"]]
        for c in DRAW_COLUMNS:
            if not np.isclose(r[c], getattr(d, c), rtol=1e-12, atol=0.0):
                raise UserError(f"--resume: {csv_path}: run {r['run']}: {c} = {r[c]!r} is not the draw of seed "
                                f"{config.seed} ({getattr(d, c)!r}); the file was changed or made otherwise")
    return {(r["controller"], r["run"]) for r in rows}


class _Progress:
    """tqdm on stderr when available, else one line per finished run."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.done, self.crashed = total, quiet, 0, 0
        self._bar = None
        if not quiet:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, file=sys.stderr, desc="sweep", unit="run", dynamic_ncols=True)
            except ImportError:
                pass

    def update(self, row: dict) -> None:
        self.done += 1
        self.crashed += row["status"] == "crashed"
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(f"last {row['controller']} #{row['run']} {row['status']}, "
                                      f"crashed {self.crashed}", refresh=False)
            self._bar.update(1)
        else:
            print(f"sweep: {self.done}/{self.total} ({row['controller']} run {row['run']}: {row['status']}), "
                  f"crashed {self.crashed}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _run_serial(tasks, scenario, plan, on_row) -> None:
    for task in tasks:
        on_row(run_task(task, scenario, plan))


def _run_dask(tasks, scenario, plan, on_row, *, workers: int | None, scheduler: str | None) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UserError("parallel sweeps need dask.distributed (pip install 'dask[distributed]'), "
                        "or pass --workers 0 to run serially") from None
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="15s")
            except (OSError, TimeoutError, ValueError) as e:
                raise UserError(f"--scheduler {scheduler}: cannot connect ({_one_line(e, 200)})") from None
        else:
            # Loopback only; the scheduler's HTTP server (dashboard) on any free port, so that
            # two sweeps on one machine don't clash on 8787.
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=":0")
            client = Client(cluster)
        with client:
            # One copy of the plan and the scenario per worker, not one per task.
            plan_f = client.scatter(plan, broadcast=True)
            scenario_f = client.scatter(scenario, broadcast=True)
            futures = {client.submit(run_task, t, scenario_f, plan_f, pure=False): t for t in tasks}
            try:
                for fut in as_completed(futures):
                    task = futures.pop(fut)
                    try:
                        row = fut.result()
                    except Exception as e:  # noqa: BLE001 - a lost worker is a crashed run, not a lost sweep
                        row = crashed_row(task, f"{type(e).__name__}: {e}")
                    on_row(row)
            finally:
                # Interrupted: don't leave tasks running on a shared cluster.
                if futures:
                    client.cancel(list(futures))
    finally:
        if cluster is not None:
            cluster.close()


def run_sweep(scenario, plan: Plan, *, out: Path, n: int = 500, controllers=CONTROLLERS,
              plant: str = "highfidelity", settings: CycleSettings | None = None, seed: int = 0,
              ranges: SweepRanges = SweepRanges(), workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, quiet: bool = False) -> dict:
    """Run (or resume) a sweep into ``out``; returns the ``summary.json`` document.

    ``workers``: processes of the local Dask cluster (``None``: one per core; ``0``: serial,
    in this process). ``scheduler``: address of an existing Dask scheduler instead.
    """
    settings = settings or CycleSettings()
    controllers = _validate(controllers, plant, n, seed, workers)
    out = Path(out)
    config = SweepConfig(seed=seed, n=n, plant=plant, controllers=controllers, scenario=scenario.name,
                         scenario_sha256=scenario.sha256(), plan_sha256=plan_digest(plan), ranges=asdict(ranges),
                         settings=_json_normalize(asdict(settings)))
    done = _prepare(out, config, settings, resume)
    (out / CONFIG_NAME).write_text(json.dumps(asdict(config), indent=1))
    plan.save(out / PLAN_NAME)

    draws = draw_runs(n, seed, ranges=ranges, base=settings)
    # Run by run, all controllers of a run together: a partial sweep compares like with like.
    tasks = [RunTask(c, plant, d, settings) for d in draws for c in controllers if (c, d.run) not in done]
    wall0 = time.perf_counter()
    progress = _Progress(len(tasks), quiet)
    with CsvLog(out / CSV_NAME) as log:
        def on_row(row):
            log.write(row)
            progress.update(row)

        try:
            if not tasks:
                pass
            elif workers == 0 and not scheduler:
                _run_serial(tasks, scenario, plan, on_row)
            else:
                _run_dask(tasks, scenario, plan, on_row, workers=workers, scheduler=scheduler)
        finally:
            progress.close()
    return write_summary(out, config, time.perf_counter() - wall0, new_runs=len(tasks))


def write_summary(out: Path, config: SweepConfig, wall_time_s: float = 0.0, new_runs: int = 0) -> dict:
    """Summarise ``sweep.csv`` (all rows, resumed ones too) into summary.json and sweep.png."""
    rows = read_rows(out / CSV_NAME)
    doc = {
        "n": config.n,
        "seed": config.seed,
        "plant": config.plant,
        "scenario": config.scenario,
        "controllers": summarize(rows, config.controllers),
        "rows": len(rows),
        "new_runs": new_runs,
        "invocation_wall_time_s": wall_time_s,  # the runs this invocation added, not a resumed sweep's total
        "ranges": config.ranges,
        "horizon": config.settings.get("mpc", {}).get("horizon"),
        "wl_drake_version": __version__,
    }
    (out / SUMMARY_NAME).write_text(json.dumps(doc, indent=1, allow_nan=False))
    sweep_figure(rows, order=config.controllers).savefig(out / FIGURE_NAME, dpi=110)
    return doc


def summary_table(doc: dict) -> str:
    """The summary as a text table."""
    from wl_drake.analysis.jobs import LABELS

    lines = [f"sweep of {doc['n']} runs per controller, {doc['plant']} plant, scenario '{doc['scenario']}', "
             f"seed {doc['seed']}",
             f"{'controller':<10} {'runs':>5} {'crashed':>7} {'diverged':>8} {'collided':>8} {'solver fail':>11} "
             f"{'mean |e|':>9} {'p95 |e|':>8} {'worst |e|':>9} {'p95 max':>8} {'worst max':>9}"]

    def f(x):
        return f"{x:.3f}" if x is not None else "-"

    for c, s in doc["controllers"].items():
        e, m = s["mean_abs_tracking_error_m"], s["max_tracking_error_m"]
        lines.append(f"{LABELS.get(c, c):<10} {s['runs']:>5} {s['crashed']:>7} {s['diverged']:>8} {s['collided']:>8} "
                     f"{s['solver_failures']:>11} {f(e['mean']):>9} {f(e['p95']):>8} {f(e['worst']):>9} "
                     f"{f(m['p95']):>8} {f(m['worst']):>9}")
    return "\n".join(lines)


def load_plan_for(scenario, plan_file, out: Path, resume: bool, *, quiet: bool = False) -> Plan:
    """The plan of a sweep: ``plan_file``; on resume the sweep's own ``plan.json``; else plan once."""
    from wl_drake.analysis.jobs import get_plan

    if plan_file:
        return load_plan(plan_file, scenario)
    if resume and (out / PLAN_NAME).exists():
        return load_plan(out / PLAN_NAME, scenario)
    return get_plan(scenario, None, quiet=quiet)
