r"""A working shift into its folder (``wl-drake operate``, issue 14): the driver
(:func:`~wl_drake.sim.shift.drive_shift`) simulates the cycles; here each one's row is booked
(:mod:`.rows`), its row and path appended and the run state saved after it
(:mod:`wl_drake.store.shift_files`), and the summary written at the end.

``--resume`` checks that the saved shift is this one (:meth:`~wl_drake.sim.shift.ShiftJob.fingerprint`),
cuts the files back to the saved state's cycles and hands the state to the driver.

The shift's folder is one output set (:class:`~wl_drake.store.outputs.OutputDir`, kind
``"shift"``): ``cycles.csv``, ``paths.csv`` and ``shift_state.pkl`` grow in place after every
cycle, marked unfinished in ``manifest.json`` (``"complete": false``) while the shift runs;
``shift.json`` (strict JSON: an undefined figure is null, with its reason) and the caller's
figure are staged and moved into place at the end, and the manifest then says complete. A
folder that held another command's set is replaced whole when the shift ends; ``--resume``
accepts only a shift's folder.
"""

from __future__ import annotations

import os
import resource
from pathlib import Path

import numpy as np

from wl_drake import strict_json
from wl_drake.analysis.shift.rows import PHASES, cycle_row, skipped_row, summarize, with_recovery
from wl_drake.errors import UserError
from wl_drake.sim.shift import CycleRun, ShiftJob, ShiftState, checked_job, drive_shift
from wl_drake.sim.snapshot import load_object, save_object
from wl_drake.store.outputs import OutputDir
from wl_drake.store.shift_files import (
    CYCLES_NAME,
    PATHS_NAME,
    SHIFT_KIND,
    STATE_NAME,
    SUMMARY_NAME,
    append_path,
    check_shift_folder,
    read_rows,
    truncate,
    write_row,
)

_NO_CYCLE = "no cycle ran (every truck pose was skipped: cycles.csv says why)"
NULL_REASONS = {
    "mean_tracking_error_m": _NO_CYCLE,
    "min_clearance_m": _NO_CYCLE,
    "min_frame_clearance_m": _NO_CYCLE,
    "traction_energy_per_tonne_kj": "no payload moved",
    "braking_energy_per_tonne_kj": "no payload moved",
    "lift_energy_per_tonne_kj": "no payload moved",
    "min_tipping_margin": _NO_CYCLE,
    **{f"mean_{k}": _NO_CYCLE for k in PHASES},
    "mean_fill_factor": _NO_CYCLE,
    "mean_driving_cycle_s": "no cycle completed",
    "driving_cycles_per_hour": "no cycle completed",
}
"""Why a figure of ``shift.json`` is null."""


_IDENTITY_NAMES = {
    "site": "site (--scenario)",
    "controller": "--controller",
    "plant": "--plant",
    "settings": "settings",
    "shift": "shift settings",
    "planner": "planner options",
    "trucks": "truck poses (--truck-poses, --truck-region, --truck-yaw-range, --seed)",
    "work_site": "the site's work_cycle section",
}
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


def _mismatch(saved: ShiftState, job: ShiftJob, out: Path) -> str:
    """The resume refusal, naming the option that differs when the saved state says."""
    found = _first_difference(saved.identity, job.identity(saved.next_cycle)) if saved.identity else None
    if not found:
        return (
            f"--resume: the shift in {out} was run with another site, tracker, plant, seed, truck poses or "
            f"settings; give the same options"
        )
    path, then, now = found
    part, _, rest = path.partition(".")
    part = part.split("[")[0]
    where = _IDENTITY_NAMES.get(part, part) + (f" {rest}" if rest and part in ("settings", "shift", "planner") else "")

    def shown(v):
        text = strict_json.dumps(v)
        return text if len(text) <= 40 else text[:37] + "..."

    return (
        f"--resume: {where} differs from the shift in {out} ({path}: {shown(then)} there, {shown(now)} now); "
        f"give the same options, or start a new shift in another --out"
    )


def resident_mb() -> float:
    """The process's resident set size now (MB): /proc on Linux, the peak elsewhere."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def no_cycle_ran(summary: dict) -> bool:
    """Whether every cycle of the shift was skipped (none was planned, so none ran)."""
    return summary["cycles"] == summary["skipped"]


def run_shift(job: ShiftJob, out: Path | OutputDir, *, resume: bool = False, progress=None) -> dict:
    """Run the shift into ``out`` (``cycles.csv``, ``paths.csv`` when a cycle ran, ``shift.json``,
    ``shift_state.pkl``); returns the summary. ``progress``: a callable taking one line per cycle.

    ``out``: the shift's folder, or the :class:`~wl_drake.store.outputs.OutputDir` (kind
    :data:`~wl_drake.store.SHIFT_KIND`) of a command that opened it and stages more files (the figure)
    before the set is committed.
    """
    if not isinstance(out, OutputDir):
        with OutputDir(out, scenario=job.scenario, kind=SHIFT_KIND) as folder:
            return run_shift(job, folder, resume=resume, progress=progress)
    job = checked_job(job)
    folder, out = out, out.path
    check_shift_folder(out, resume)
    saved = None
    if resume:
        saved: ShiftState = load_object(out / STATE_NAME, "shift state")
        if not (
            isinstance(saved, ShiftState)
            and isinstance(saved.next_cycle, int)
            and saved.next_cycle >= 0
            and isinstance(saved.fingerprint, str)
        ):
            raise UserError(f"{out / STATE_NAME}: not a shift state written by wl-drake operate")
        if saved.next_cycle > len(job.trucks):
            raise UserError(f"--cycles {len(job.trucks)}: the shift in {out} has run {saved.next_cycle} cycles already")
        if saved.fingerprint != job.fingerprint(saved.next_cycle):
            raise UserError(_mismatch(saved, job, out))
    folder.kind = SHIFT_KIND  # what --resume looks for in the manifest
    # Grown in place after every cycle, unfinished in the manifest until the shift ends.
    book = _FolderBook(job, *(folder.live(n) for n in (CYCLES_NAME, PATHS_NAME, STATE_NAME)), progress)
    if resume:
        truncate(out, saved.next_cycle)
    drive_shift(job, book, saved, progress=progress)
    summary = summarize(read_rows(book.cycles), working_hour_min=job.settings.work_cycle.working_hour_min)
    doc = {
        **summary,
        "controller": job.controller,
        "plant": job.plant,
        "scenario": job.scenario.name,
        "seed": job.settings.seed,
        "replan": job.settings.replan.policy,
        "supervisor": job.settings.supervisor.enabled,
        "collision_model": job.planner.collision_model,
        "timing": job.planner.timing,
    }
    strict_json.write_json(folder.staging / SUMMARY_NAME, strict_json.with_null_reasons(doc, NULL_REASONS))
    return summary


class _FolderBook:
    """The :class:`~wl_drake.sim.shift.ShiftBook` of a shift's folder: rows into ``cycles``, paths into
    ``paths``, the state into ``state``."""

    def __init__(self, job: ShiftJob, cycles: Path, paths: Path, state: Path, progress):
        self.job, self.cycles, self.paths, self.state, self.progress = job, cycles, paths, state, progress

    def skipped(self, k, t, truck, start, planning) -> dict:
        return skipped_row(k, t, truck, start, planning, resident_mb())

    def ran(self, k, run: CycleRun, planning, truck, start) -> dict:
        result = run.result
        mass = self.job.settings.highfidelity.mass
        loaded = result.t < run.final.half_end(0)
        payload_kg = run.work.fill.payload_kg
        mass_kg = mass.operating_mass + np.where(loaded, payload_kg, 0.0)
        row = cycle_row(
            k,
            result,
            planning.plan,
            planning.scenario,
            truck=truck,
            start=start,
            forces=run.forces,
            mass_kg=mass_kg,
            payload_t=payload_kg / 1e3,
            dump_tolerance_m=self.job.shift.dump_tolerance_m,
            planning=planning,
            rss_mb=resident_mb(),
        )
        # The driven halves end where the plan in force did (a replan may have lengthened it); the cycle
        # model adds the dwells (fill, dump, a wait for the boom) to them, and the wait for the plan before it.
        row.update(run.work.columns(run.work.phases(run.t_arrive - run.t_start, run.t_end - run.t_arrive)))
        row["cycle_time_s"] += planning.wait_s
        append_path(self.paths, k, result)
        if run.recovery is not None:  # the wait for the return's plan and the return: the same cycle's path
            for driven, _ in run.recovery.driven:
                append_path(self.paths, k, driven)
        return with_recovery(row, run.recovery, mass.operating_mass)

    def booked(self, k, row: dict, state: ShiftState) -> None:
        write_row(self.cycles, row)
        save_object(state, self.state)
        if self.progress:
            self.progress(_progress_line(k, len(self.job.trucks), row))


def _progress_line(k: int, n: int, row: dict) -> str:
    if row["status"] == "skipped":
        return (
            f"cycle {k + 1}/{n}: skipped ({'unreachable' if row['confirmed_unreachable'] else 'not confirmed'}): "
            f"{row['skip_reason'][:160]}"
        )
    back = (
        f"; return to the pile from {row['recovery_distance_m']:.1f} m {row['recovery']} in {row['recovery_s']:.1f} s"
        + (f" ({row['recovery_reason'][:120]})" if row["recovery_reason"] else "")
        if row.get("recovery")
        else ""
    )
    return (
        f"cycle {k + 1}/{n}: {row['status']}, {row['cycle_time_s']:.1f} s (N {row['N0']}+{row['N1']}; fill "
        f"{row['fill_s']:.1f} s, boom wait {row['boom_wait_s']:.1f} s), "
        f"error {row['mean_error_m']:.3f} m, clearance {row['min_clearance_m']:.2f} m (axle points), "
        f"frames {row['min_frame_clearance_m']:.2f} m, {row['payload_t']:.1f} t, "
        f"stops {row['safe_stops']}, replans {row['replans']}; waited {row['plan_wait_s']:.1f} s for its plan; "
        f"wall: planning {row['planning_wall_s']:.1f} s (blocked {row['plan_blocked_wall_s']:.1f} s), "
        f"tracking {row['tracking_wall_s']:.1f} s{back}"
    )
