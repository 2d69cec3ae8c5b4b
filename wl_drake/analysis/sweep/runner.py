"""Running a sweep: its arguments, its directory, its config and resume, its summary.

Output in the sweep directory:

``sweep.csv``
    one row per (controller, run): the draw and the run's metrics, appended and flushed as
    runs finish (:mod:`wl_drake.analysis.sweep.rows`).
``summary.json``
    the per-controller summary (:func:`~wl_drake.analysis.sweep.rows.summarize`).
``sweep.png``
    empirical CDFs of the per-run mean and max tracking errors, one line per controller.
``sweep_config.json``, ``plan.json``
    what fixes the draws and the runs (seed, n, ranges, plant, settings, scenario and plan
    hashes), checked by ``--resume``, and the plan every run tracked.
``manifest.json``
    the folder's manifest (:mod:`wl_drake.store.outputs`).

sweep.csv, sweep_config.json and plan.json are what ``--resume`` continues from, so they are
written in place at the start (:meth:`~wl_drake.store.outputs.OutputDir.live`) and the
manifest marks them unfinished until the sweep ends; summary.json and sweep.png are staged and
moved into place at the end, with the manifest written last.

The runs themselves, serial or on ``dask.distributed``, are carried out by
:mod:`wl_drake.analysis.sweep.execution`.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wl_drake import strict_json
from wl_drake.analysis.limits import MAX_RUNS, max_workers
from wl_drake.analysis.sweep.draws import SweepRanges, draw_runs
from wl_drake.analysis.sweep.execution import run_dask, run_serial
from wl_drake.analysis.sweep.figure import sweep_figure
from wl_drake.analysis.sweep.rows import DRAW_COLUMNS, CsvLog, RunTask, read_rows, summarize
from wl_drake.control import checked_trackers
from wl_drake.errors import UserError
from wl_drake.planning import Plan, load_plan
from wl_drake.sim import CycleSettings, plant_spec
from wl_drake.site import ConfigError, parse_document, read_text
from wl_drake.store.outputs import OutputDir, write_text_atomic
from wl_drake.version import __version__

CSV_NAME = "sweep.csv"
SUMMARY_NAME = "summary.json"
CONFIG_NAME = "sweep_config.json"
FIGURE_NAME = "sweep.png"
PLAN_NAME = "plan.json"


def plan_digest(plan: Plan) -> str:
    """Content hash of a plan (its canonical JSON)."""
    text = strict_json.dumps(plan.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _json_normalize(obj):
    return json.loads(strict_json.dumps(obj, sort_keys=True))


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
                what = {
                    "seed": "--seed",
                    "plant": "--plant",
                    "scenario_sha256": "scenario",
                    "plan_sha256": "plan",
                    "ranges": "draw ranges",
                    "settings": "settings",
                }[key]
                shown = f"{old[key]!r} there, {mine!r} now" if key in ("seed", "plant") else "they differ"
                raise UserError(
                    f"--resume: {what} differs from the sweep in {where.parent} ({shown}); "
                    f"resume with the same {what}, or start a new sweep in another --out"
                )


SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
"""The address schemes of a Dask scheduler (``distributed.comm``)."""


def check_scheduler(address: str | None) -> None:
    """Refuse, before any work, a ``--scheduler`` that is not a Dask address ``[SCHEME://]HOST:PORT``
    (Dask requires the port; whether a scheduler listens there is known only on connecting)."""
    if address is None:
        return
    scheme, sep, location = address.rpartition("://")
    if sep and scheme not in SCHEDULER_SCHEMES:
        raise UserError(f"--scheduler {address}: unknown scheme '{scheme}' (one of {', '.join(SCHEDULER_SCHEMES)})")
    if scheme == "inproc":
        return
    host, colon, port = location.rpartition(":")
    if not colon or not host.strip("[]") or not port.isdigit() or not 0 < int(port) < 65536:
        raise UserError(
            f"--scheduler {address}: not a Dask scheduler address (tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786)"
        )


def check_sweep_args(controllers, plant: str, n: int, seed: int, workers, scheduler: str | None = None) -> list[str]:
    """Refuse bad sweep arguments (UserError, exit 2), before any work; returns the controllers, each once."""
    check_scheduler(scheduler)
    if not 1 <= n <= MAX_RUNS:
        raise UserError(f"--n: must be an integer in [1, {MAX_RUNS}], got {n}")
    if seed < 0:
        raise UserError(f"--seed: must be >= 0, got {seed}")
    plant_spec(plant, "--plant")
    controllers = checked_trackers(controllers)
    if workers is not None and not 0 <= workers <= max_workers():
        raise UserError(f"--workers: must be an integer in [0, {max_workers()}] (4 per core), got {workers}")
    return controllers


def check_sweep_folder(out, resume: bool) -> None:
    """Refuse, before any work, a folder that holds a sweep when not resuming, or none when resuming."""
    out = Path(out)
    csv_path, cfg_path = out / CSV_NAME, out / CONFIG_NAME
    if not resume and (csv_path.exists() or cfg_path.exists()):
        raise UserError(
            f"--out {out}: already holds a sweep ({CSV_NAME} or {CONFIG_NAME}); "
            f"pass --resume to continue it, or choose another --out"
        )
    if resume and not cfg_path.is_file():
        raise UserError(f"--resume: {cfg_path} not found; nothing to resume (run without --resume to start)")


def _prepare(out: Path, config: SweepConfig, settings: CycleSettings, resume: bool) -> set[tuple[str, int]]:
    """Check the directory against ``resume``; returns the (controller, run) pairs already done."""
    check_sweep_folder(out, resume)
    if not resume:
        return set()
    csv_path, cfg_path = out / CSV_NAME, out / CONFIG_NAME
    try:  # the strict parser every configuration goes through (repeated keys, binary files: one line)
        old = parse_document(read_text(cfg_path, "sweep config"), str(cfg_path))
    except ConfigError as e:
        raise UserError(f"--resume: {e}") from None
    if not isinstance(old, dict):
        raise UserError(f"--resume: {cfg_path}: not a sweep_config.json")
    config.check_resume(old, cfg_path)
    if config.n < int(old.get("n", 0)):
        raise UserError(
            f"--resume: --n {config.n} is smaller than the n = {old['n']} of the sweep in {out}; "
            f"pass --n {old['n']} or more"
        )
    config.controllers = list(dict.fromkeys(list(old.get("controllers", [])) + config.controllers))
    rows = read_rows(csv_path, repair=True) if csv_path.exists() else []
    draws = {
        d.run: d
        for d in draw_runs(
            max([r["run"] for r in rows], default=-1) + 1,
            config.seed,
            ranges=SweepRanges(**config.ranges),
            base=settings,
        )
    }
    for r in rows:
        d = draws[r["run"]]
        for c in DRAW_COLUMNS:
            if not np.isclose(r[c], getattr(d, c), rtol=1e-12, atol=0.0):
                raise UserError(
                    f"--resume: {csv_path}: run {r['run']}: {c} = {r[c]!r} is not the draw of seed "
                    f"{config.seed} ({getattr(d, c)!r}); the file was changed or made otherwise"
                )
    return {(r["controller"], r["run"]) for r in rows}


class _Progress:
    """A tqdm bar on stderr (stdout stays for the summary table)."""

    def __init__(self, total: int, quiet: bool):
        self.crashed = 0
        self._bar = None if quiet else tqdm(total=total, file=sys.stderr, desc="sweep", unit="run", dynamic_ncols=True)

    def update(self, row: dict) -> None:
        self.crashed += row["status"] == "crashed"
        if self._bar is not None:
            self._bar.set_postfix_str(
                f"last {row['controller']} #{row['run']} {row['status']}, crashed {self.crashed}", refresh=False
            )
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_sweep(
    scenario,
    plan: Plan,
    *,
    out: Path | OutputDir,
    n: int = 500,
    controllers=("lpv", "lti", "nl"),
    plant: str = "highfidelity",
    settings: CycleSettings | None = None,
    seed: int = 0,
    ranges: SweepRanges = SweepRanges(),  # noqa: B008 (a frozen dataclass: one shared default is safe)
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    quiet: bool = False,
) -> dict:
    """Run (or resume) a sweep into ``out``; returns the ``summary.json`` document.

    ``out``: the sweep's folder, or the :class:`~wl_drake.store.outputs.OutputDir` of a
    command that opened it. ``workers``: processes of the local Dask cluster (``None``: one per
    core; ``0``: serial, in this process). ``scheduler``: address of an existing Dask scheduler
    instead.
    """
    if not isinstance(out, OutputDir):
        with OutputDir(out, scenario=scenario) as folder:
            return run_sweep(
                scenario,
                plan,
                out=folder,
                n=n,
                controllers=controllers,
                plant=plant,
                settings=settings,
                seed=seed,
                ranges=ranges,
                workers=workers,
                scheduler=scheduler,
                resume=resume,
                quiet=quiet,
            )
    settings = settings or CycleSettings()
    controllers = check_sweep_args(controllers, plant, n, seed, workers, scheduler)
    config = SweepConfig(
        seed=seed,
        n=n,
        plant=plant,
        controllers=controllers,
        scenario=scenario.name,
        scenario_sha256=scenario.sha256(),
        plan_sha256=plan_digest(plan),
        ranges=asdict(ranges),
        settings=_json_normalize(asdict(settings)),
    )
    done = _prepare(out.path, config, settings, resume)
    # What --resume continues from, in place from the start (unfinished in the manifest until the end).
    write_text_atomic(out.live(CONFIG_NAME), strict_json.dumps(asdict(config), indent=1))
    write_text_atomic(out.live(PLAN_NAME), strict_json.dumps(plan.to_dict(), indent=1))

    draws = draw_runs(n, seed, ranges=ranges, base=settings)
    # Run by run, all controllers of a run together: a partial sweep compares like with like.
    tasks = [RunTask(c, plant, d, settings) for d in draws for c in controllers if (c, d.run) not in done]
    wall0 = time.perf_counter()
    progress = _Progress(len(tasks), quiet)
    with CsvLog(out.live(CSV_NAME)) as log:

        def on_row(row):
            log.write(row)
            progress.update(row)

        try:
            if not tasks:
                pass
            elif workers == 0 and not scheduler:
                run_serial(tasks, scenario, plan, on_row)
            else:
                run_dask(tasks, scenario, plan, on_row, workers=workers, scheduler=scheduler)
        finally:
            progress.close()
    return write_summary(out.path, config, time.perf_counter() - wall0, new_runs=len(tasks), into=out.staging)


def write_summary(
    out: Path, config: SweepConfig, wall_time_s: float = 0.0, new_runs: int = 0, *, into: Path | None = None
) -> dict:
    """Summarise ``out``'s sweep.csv (all rows, resumed ones too) into summary.json and sweep.png,
    written into ``into`` (default: ``out``)."""
    into = Path(into or out)
    rows = read_rows(Path(out) / CSV_NAME)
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
    strict_json.write_json(into / SUMMARY_NAME, doc)
    sweep_figure(rows, order=config.controllers).savefig(into / FIGURE_NAME, dpi=110)
    return doc


def load_plan_for(scenario, plan_file, out: Path, resume: bool) -> Plan | None:
    """The plan of a sweep, read before any work: ``plan_file``; on resume the sweep's own
    ``plan.json``; None when there is none (the command plans once)."""
    if plan_file:
        return load_plan(plan_file, scenario)
    if resume and (Path(out) / PLAN_NAME).is_file():
        return load_plan(Path(out) / PLAN_NAME, scenario)
    return None
