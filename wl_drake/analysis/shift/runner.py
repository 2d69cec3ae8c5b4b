r"""A working shift: K loading cycles in a row in one diagram and one Simulator (issue 14).

Per cycle k (:func:`run_shift`):

1. the truck is placed at this cycle's pose (:func:`~wl_drake.site.truck.place_truck`);
2. the cycle is planned from the machine's measured pose (the plant's ``state`` output) to the
   truck's unloading pose and back to the pile (:func:`~.planning.plan_shift_cycle`); a cycle
   that does not plan is booked ``skipped`` with its reason, and the machine stays where it stands;
3. the plan and the placed site go into the plan source's Context state
   (:meth:`~wl_drake.control.PlanSource.begin_cycle`): tracker, supervisor (its ``obstacles``
   input), replanner and metrics see the same truck;
4. payload events: the bucket is full as the machine leaves (the plant's dump time set to
   infinity) and dumped when half 0 of the plan in force ends at the unloading pose;
5. the Simulator advances to the end of the plan in force (replans by the source's policy,
   ``deviation`` by default), the cycle's row is booked from the loggers, which are then
   cleared (no whole-shift log in memory), and the run state is saved (``shift_state.pkl``).

``--resume`` rebuilds the diagram, restores the saved Context and goes on from the next cycle:
every cycle starts with ``Simulator.Initialize()`` (whether resumed or not), so that the
integrator starts each cycle alike and the rows equal an uninterrupted shift's, wall-time
columns aside.

The shift's folder is one output set (:class:`~wl_drake.analysis.outputs.OutputDir`, kind
``"shift"``): ``cycles.csv``, ``paths.csv`` and ``shift_state.pkl`` grow in place after every
cycle, marked unfinished in ``manifest.json`` (``"complete": false``) while the shift runs;
``shift.json`` (strict JSON: an undefined figure is null, with its reason) and the caller's
figure are staged and moved into place at the end, and the manifest then says complete. A
folder that held another command's set is replaced whole when the shift ends; ``--resume``
accepts only a shift's folder.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, ExtractSimulatorConfig, Simulator

from wl_drake import strict_json
from wl_drake.analysis.outputs import OutputDir, read_manifest
from wl_drake.analysis.shift.planning import plan_shift_cycle
from wl_drake.analysis.shift.rows import cycle_row, read_rows, skipped_row, summarize, write_row
from wl_drake.analysis.shift.settings import ShiftSettings
from wl_drake.errors import UserError
from wl_drake.planning import PlannerOptions
from wl_drake.sim import (
    CycleSettings,
    WallClockWatch,
    advance,
    build_loading_cycle,
    collect_result,
    initial_state,
    plant_spec,
)
from wl_drake.sim.snapshot import load_object, restore_snapshot, save_object, take_snapshot
from wl_drake.site.truck import TruckPose

CYCLES_NAME, SUMMARY_NAME, STATE_NAME, PATHS_NAME = "cycles.csv", "shift.json", "shift_state.pkl", "paths.csv"
PATH_PERIOD_S = 0.5
"""Rate of the driven paths kept for the shift figure (s)."""
SHIFT_KIND = "shift"
"""The manifest's ``kind`` of a shift's folder."""
_NO_CYCLE = "no cycle ran (every truck pose was skipped: cycles.csv says why)"
NULL_REASONS = {
    "mean_tracking_error_m": _NO_CYCLE, "min_clearance_m": _NO_CYCLE,
    "traction_energy_per_tonne_kj": "no payload moved", "braking_energy_per_tonne_kj": "no payload moved",
}
"""Why a figure of ``shift.json`` is null."""


@dataclass
class ShiftJob:
    """What a shift runs: the site, the trackers and plant, the truck poses (one per cycle)."""

    scenario: object
    trucks: list[TruckPose]
    controller: str = "lpv"
    plant: str = "highfidelity"
    settings: CycleSettings | None = None
    shift: ShiftSettings | None = None
    planner: PlannerOptions | None = None

    def identity(self, cycles: int) -> dict:
        """What a resumed shift must share with the saved one after ``cycles`` cycles, as JSON data:
        everything but the truck poses of later cycles (a shift may be extended)."""
        doc = {"site": self.scenario.sha256(), "controller": self.controller, "plant": self.plant,
               "settings": asdict(self.settings), "shift": asdict(self.shift), "planner": asdict(self.planner),
               "trucks": [asdict(t) for t in self.trucks[:cycles]]}
        return json.loads(strict_json.dumps(doc, sort_keys=True, default=str))

    def fingerprint(self, cycles: int) -> str:
        """The hash of :meth:`identity`."""
        return hashlib.sha256(strict_json.dumps(self.identity(cycles), sort_keys=True).encode()).hexdigest()


@dataclass
class _Saved:
    """What ``shift_state.pkl`` holds: the driver's own state beside the Context's."""

    fingerprint: str
    next_cycle: int
    knots: tuple | None
    snapshot: object
    plan: object
    scenario: object
    identity: dict | None = None
    """:meth:`ShiftJob.identity` of the saved shift, to say which option differs (None in older files)."""


_IDENTITY_NAMES = {"site": "site (--scenario)", "controller": "--controller", "plant": "--plant",
                   "settings": "settings", "shift": "shift settings", "planner": "planner options",
                   "trucks": "truck poses (--truck-poses, --truck-region, --truck-yaw-range, --seed)"}
"""The options behind each part of :meth:`ShiftJob.identity`, as the resume message names them."""


def _first_difference(old, new, path: str = ""):
    """``(path, old value, new value)`` of the first leaf where two JSON documents differ; None when equal."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            child = f"{path}.{key}" if path else str(key)
            if key not in old or key not in new:
                return child, old.get(key), new.get(key)
            found = _first_difference(old[key], new[key], child)
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new)):
            found = _first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    return None if old == new else (path, old, new)


def _mismatch(saved: _Saved, job: ShiftJob, out: Path) -> str:
    """The resume refusal, naming the option that differs when the saved state says."""
    found = _first_difference(saved.identity, job.identity(saved.next_cycle)) if saved.identity else None
    if not found:
        return (f"--resume: the shift in {out} was run with another site, tracker, plant, seed, truck poses or "
                f"settings; give the same options")
    path, then, now = found
    part, _, rest = path.partition(".")
    part = part.split("[")[0]
    where = _IDENTITY_NAMES.get(part, part) + (f" {rest}" if rest and part in ("settings", "shift", "planner") else "")

    def shown(v):
        text = strict_json.dumps(v)
        return text if len(text) <= 40 else text[:37] + "..."

    return (f"--resume: {where} differs from the shift in {out} ({path}: {shown(then)} there, {shown(now)} now); "
            f"give the same options, or start a new shift in another --out")


def resident_mb() -> float:
    """The process's resident set size now (MB): /proc on Linux, the peak elsewhere."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Loop:
    """The diagram, its Simulator and handles, built at the first cycle that plans."""

    def __init__(self, job: ShiftJob, plan, scenario):
        self.diagram, self.systems = build_loading_cycle(scenario, plan, controller=job.controller, plant=job.plant,
                                                         settings=job.settings, log_forces=True)
        self.simulator = Simulator(self.diagram)
        self.watch = WallClockWatch(self.simulator, job.settings.wall_time_guard)
        self.watch.pause()
        self.integrator_config = ExtractSimulatorConfig(self.simulator)
        self.root = self.simulator.get_mutable_context()
        s = self.systems
        self.plant_ctx = s.plant.GetMyMutableContextFromRoot(self.root)
        self.source_ctx = s.source.GetMyMutableContextFromRoot(self.root)

    def start_cycle(self) -> None:
        """A fresh integrator (same configuration) and ``Initialize()``: a cycle starts alike whether the
        shift ran through or was resumed (the integrator's step-size history is not in the Context)."""
        # The configuration carries a start time, which ApplySimulatorConfig writes into the context.
        self.integrator_config.start_time = self.root.get_time()
        ApplySimulatorConfig(self.integrator_config, self.simulator)
        self.watch.pause()  # the planning since the last cycle is not the simulation's
        self.simulator.Initialize()
        self.watch.restart(self.root.get_time())  # each cycle's budget: its own wall and simulated time

    def measured(self) -> tuple[float, np.ndarray]:
        return self.root.get_time(), np.asarray(self.systems.plant.GetOutputPort("state").Eval(self.plant_ctx), float)

    def set_payload(self, until: float) -> None:
        # Every plant keeps the contract (a plant without a payload ignores the event).
        self.systems.plant.set_payload_until(self.plant_ctx, until)

    def advance_while(self, end) -> None:
        """Advance until ``end(plan in force)``: a replan may move it."""
        while True:
            t_end = end(self.systems.source.plan_in_force(self.source_ctx))
            if self.root.get_time() >= t_end - 1e-9:
                return
            advance(self.simulator, self.systems, t_end, watch=self.watch)

    def drain(self) -> None:
        s = self.systems
        for sink in (s.state_log, s.speed_log, s.command_log, s.reference_log, s.step_log, s.stop_log, s.force_log):
            if sink is not None:
                sink.FindMutableLog(self.root).Clear()
        s.source.drain(self.source_ctx)
        s.tracker.drop_wall_times(before=self.root.get_time())  # the side log of the steps drained


def check_shift_folder(out: Path, resume: bool) -> None:
    """A new shift needs a folder without one; ``--resume`` needs a shift's folder (its manifest's kind
    ``shift``, or, written before shifts had one, no manifest) with its saved state."""
    out = Path(out)
    manifest = read_manifest(out)
    is_shift = manifest is not None and manifest.get("kind") == SHIFT_KIND
    if resume and not (out / STATE_NAME).is_file():
        raise UserError(f"--resume: {out} holds no shift to resume (no {STATE_NAME})")
    if resume and manifest is not None and not is_shift:
        raise UserError(f"--resume: {out} holds no shift to resume (its manifest.json is of another command's "
                        f"files: {' '.join(manifest.get('command_line', [])[:2]) or 'unknown'})")
    if not resume and (is_shift or (out / CYCLES_NAME).exists()):
        raise UserError(f"--out {out} already holds a shift ({CYCLES_NAME}): pass --resume to continue it, "
                        f"or choose another folder")


def no_cycle_ran(summary: dict) -> bool:
    """Whether every cycle of the shift was skipped (none was planned, so none ran)."""
    return summary["cycles"] == summary["skipped"]


def run_shift(job: ShiftJob, out: Path | OutputDir, *, resume: bool = False, progress=None) -> dict:
    """Run the shift into ``out`` (``cycles.csv``, ``paths.csv`` when a cycle ran, ``shift.json``,
    ``shift_state.pkl``); returns the summary. ``progress``: a callable taking one line per cycle.

    ``out``: the shift's folder, or the :class:`~wl_drake.analysis.outputs.OutputDir` (kind
    :data:`SHIFT_KIND`) of a command that opened it and stages more files (the figure) before the
    set is committed.
    """
    if not isinstance(out, OutputDir):
        with OutputDir(out, scenario=job.scenario, kind=SHIFT_KIND) as folder:
            return run_shift(job, folder, resume=resume, progress=progress)
    job = replace(job, settings=job.settings or CycleSettings(), shift=job.shift or ShiftSettings(),
                  planner=job.planner or PlannerOptions())
    job.shift.validate()
    # A shift runs on every installed plant: it loads and dumps through the plant's set_payload_until.
    plant_spec(job.plant, "--plant")
    if job.settings.mpc.obstacle_rows:
        raise UserError("mpc.obstacle_rows: the trackers' clearance rows are built for a fixed obstacle set; a shift "
                        "moves the truck every cycle (the supervisor guards it): turn them off")
    if job.settings.replan.policy == "start":
        raise UserError("--replan start: every cycle of a shift is planned from the measured pose already; "
                        "use deviation (default), cusp or never")
    folder, out = out, out.path
    check_shift_folder(out, resume)
    loop, knots, first = None, None, 0
    if resume:
        saved: _Saved = load_object(out / STATE_NAME, "shift state")
        if not (isinstance(saved, _Saved) and isinstance(saved.next_cycle, int) and saved.next_cycle >= 0
                and isinstance(saved.fingerprint, str)):
            raise UserError(f"{out / STATE_NAME}: not a shift state written by wl-drake operate")
        if saved.next_cycle > len(job.trucks):
            raise UserError(f"--cycles {len(job.trucks)}: the shift in {out} has run {saved.next_cycle} cycles already")
        if saved.fingerprint != job.fingerprint(saved.next_cycle):
            raise UserError(_mismatch(saved, job, out))
        first, knots = saved.next_cycle, saved.knots
    folder.kind = SHIFT_KIND  # what --resume looks for in the manifest
    # Grown in place after every cycle, unfinished in the manifest until the shift ends.
    cycles_csv, paths_csv, state_pkl = (folder.live(n) for n in (CYCLES_NAME, PATHS_NAME, STATE_NAME))
    if resume:
        _truncate(out, first)
        if saved.snapshot is not None:
            loop = _Loop(job, saved.plan, saved.scenario)
            restore_snapshot(loop.root, saved.snapshot)
    payload_t = job.settings.highfidelity.mass.payload_mass / 1e3
    for k in range(first, len(job.trucks)):
        truck = job.trucks[k]
        t, x = loop.measured() if loop is not None else (0.0, initial_state(job.scenario, job.settings))
        cp = plan_shift_cycle(job.scenario, truck, x, t, cfg=job.planner, settings=job.shift, n_start=knots)
        if cp.plan is None:
            row = skipped_row(k, t, truck, x, cp, resident_mb())
        else:
            knots = cp.knots
            if loop is None:
                loop = _Loop(job, cp.plan, cp.scenario)
                loop.systems.plant.set_initial_state(loop.plant_ctx, x, 0.0)
            else:
                loop.systems.source.begin_cycle(loop.source_ctx, cp.plan, cp.scenario)
            row = _run_cycle(loop, k, cp, truck, x, job, payload_t, paths_csv)
        write_row(cycles_csv, row)
        save_object(_Saved(job.fingerprint(k + 1), k + 1, knots, take_snapshot(loop.root) if loop else None,
                           loop.systems.source.plan_in_force(loop.source_ctx) if loop else None,
                           loop.systems.source.source_state(loop.source_ctx).scenario if loop else None,
                           job.identity(k + 1)),
                    state_pkl)
        if progress:
            progress(_progress_line(k, len(job.trucks), row))
    summary = summarize(read_rows(cycles_csv))
    doc = {**summary, "controller": job.controller, "plant": job.plant, "scenario": job.scenario.name,
           "seed": job.settings.seed, "replan": job.settings.replan.policy,
           "supervisor": job.settings.supervisor.enabled}
    strict_json.write_json(folder.staging / SUMMARY_NAME, strict_json.with_null_reasons(doc, NULL_REASONS))
    return summary


def _run_cycle(loop: _Loop, k: int, cp, truck, x_start, job: ShiftJob, payload_t: float, paths: Path) -> dict:
    plan, placed = cp.plan, cp.scenario
    t_c = plan.t0
    loop.set_payload(math.inf)  # loaded at the pile, as the machine leaves
    loop.start_cycle()
    wall0 = time.perf_counter()
    loop.advance_while(lambda p: p.half_end(0))
    loop.set_payload(loop.root.get_time())  # dumped at the unloading pose
    loop.advance_while(lambda p: p.end_time)
    t_end = loop.root.get_time()
    s = loop.systems
    result = collect_result(s, loop.root, sim_time_s=t_end - t_c, wall_time_s=time.perf_counter() - wall0)
    # A stop latched in the last cycle is released at the supervisor's first check of this one.
    result = replace(result, safe_stops=[st for st in result.safe_stops if st.t >= t_c - 1e-9])
    forces = s.force_log.FindLog(loop.root).data().T if s.force_log is not None else None
    mass = job.settings.highfidelity.mass
    final = s.source.plan_in_force(loop.source_ctx)
    loaded = result.t < final.half_end(0)
    mass_kg = mass.operating_mass + np.where(loaded, mass.payload_mass, 0.0)
    row = cycle_row(k, result, plan, placed, truck=truck, start=x_start, forces=forces, mass_kg=mass_kg,
                    payload_t=payload_t, dump_tolerance_m=job.shift.dump_tolerance_m, planning=cp,
                    rss_mb=resident_mb())
    row["cycle_time_s"] = t_end - t_c  # the plan in force's end: a replan may have lengthened it
    _append_path(paths, k, result)
    loop.drain()
    return row


def _append_path(path: Path, k: int, result) -> None:
    """The cycle's driven pose at :data:`PATH_PERIOD_S`, for the shift figure and its replay."""
    stride = max(1, int(round(PATH_PERIOD_S / max(np.median(np.diff(result.t)), 1e-9)))) if len(result.t) > 1 else 1
    new = not path.exists()
    with open(path, "a", encoding="utf-8") as f:
        if new:
            f.write("cycle,t,x,y,theta,gamma\n")
        for ti, xi in zip(result.t[::stride], result.x[::stride]):
            f.write(",".join([str(k), *(repr(float(v)) for v in (ti, *xi))]) + "\n")


def _truncate(out: Path, next_cycle: int) -> None:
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


def _progress_line(k: int, n: int, row: dict) -> str:
    if row["status"] == "skipped":
        return f"cycle {k + 1}/{n}: skipped ({'unreachable' if row['confirmed_unreachable'] else 'not confirmed'}): " \
               f"{row['skip_reason'][:160]}"
    return (f"cycle {k + 1}/{n}: {row['status']}, {row['cycle_time_s']:.1f} s (N {row['N0']}+{row['N1']}), "
            f"error {row['mean_error_m']:.3f} m, clearance {row['min_clearance_m']:.2f} m, {row['payload_t']:.1f} t, "
            f"stops {row['safe_stops']}, replans {row['replans']}; planning {row['planning_wall_s']:.1f} s, "
            f"tracking {row['tracking_wall_s']:.1f} s")
