r"""A working shift: K loading cycles in a row in one diagram and one Simulator (issue 14).

Per cycle k (:func:`drive_shift`):

1. the truck is placed at this cycle's pose (:func:`~wl_drake.site.truck.place_truck`);
2. the cycle is planned to the truck's unloading pose and back to the pile
   (:func:`~wl_drake.planning.plan_requested_cycle`): ahead, while cycle k - 1 is driven, from where
   that one's plan ends (``ShiftSettings.plan_ahead``, in a worker process when ``plan_workers`` is 1:
   :mod:`.worker`), or from the machine's measured pose (the plant's ``state`` output: the first
   cycle, after a skipped one, or without planning ahead). The plan is available a stated latency
   after its request, in simulated time; a cycle due earlier waits for it, the machine standing
   (:func:`_timed`). A cycle that does not plan is booked ``skipped`` with its reason, and the
   machine stays where it stands;
3. the plan and the placed site go into the plan source's Context state
   (:meth:`~wl_drake.control.PlanSource.begin_cycle`): tracker, supervisor (its ``obstacles``
   input), replanner and metrics see the same truck;
4. payload and boom events (the boom lifts as the machine leaves the pile and lowers as it leaves the
   truck; half 0 is planned no shorter than the lift, :mod:`wl_drake.sim.shift.work`): the bucket is
   full (its payload the cycle's fill) as the machine leaves (the plant's dump time set to
   infinity) and dumped when half 0 of the plan in force ends at the unloading pose;
5. the Simulator advances to the end of the plan in force (replans by the source's policy,
   ``deviation`` by default); a machine that ended short of the pile is driven back to it first
   (:mod:`.recovery`; one that does not get back has the next cycle planned from where it stands, the
   plan made ahead dropped); the cycle's row is booked from the loggers (:class:`ShiftBook`:
   what a row holds and where it is written belong to the layers above), which are then
   cleared (no whole-shift log in memory), and the run state is handed to the book to be saved.

``--resume`` (a saved :class:`ShiftState`) rebuilds the diagram, restores the saved Context and goes on from the next cycle:
every cycle starts with ``Simulator.Initialize()`` (whether resumed or not), so that the
integrator starts each cycle alike and the rows equal an uninterrupted shift's, wall-time
columns aside.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, replace
from typing import Protocol

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, ExtractSimulatorConfig

from wl_drake import strict_json
from wl_drake.errors import UserError
from wl_drake.planning import CyclePlan, CycleRequest, Plan, PlannerOptions, ShiftSettings, cycle_latency_s, retimed
from wl_drake.sim.builder import build_loading_cycle, initial_state
from wl_drake.sim.plants import plant_spec
from wl_drake.sim.settings import CycleSettings
from wl_drake.sim.shift.records import CycleRun, stops_of_cycle
from wl_drake.sim.shift.recovery import return_if_short
from wl_drake.sim.shift.work import CycleWork, WorkModel
from wl_drake.sim.shift.worker import ShiftPlanner
from wl_drake.sim.simulate import ClosedLoop, RunResult, WallClockWatch, collect_result
from wl_drake.sim.snapshot import restore_snapshot, take_snapshot
from wl_drake.site.truck import TruckPose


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
    plan_workers: int = 0
    """Worker processes that plan ahead (0: in this process, 1: one beside the simulation, issue 26). Not
    in :meth:`identity`: the shift is the same either way, only its wall time differs."""

    def identity(self, cycles: int) -> dict:
        """What a resumed shift must share with the saved one after ``cycles`` cycles, as JSON data:
        everything but the truck poses of later cycles (a shift may be extended)."""
        doc = {
            "site": self.scenario.sha256(),
            "controller": self.controller,
            "plant": self.plant,
            "settings": asdict(self.settings),
            "shift": asdict(self.shift),
            "planner": asdict(self.planner),
            "trucks": [asdict(t) for t in self.trucks[:cycles]],
            "work_site": asdict(self.scenario.work_cycle),  # not in the site's hash (Scenario.sha256)
        }
        return json.loads(strict_json.dumps(doc, sort_keys=True, default=str))

    def fingerprint(self, cycles: int) -> str:
        """The hash of :meth:`identity`."""
        return hashlib.sha256(strict_json.dumps(self.identity(cycles), sort_keys=True).encode()).hexdigest()


SHIFT_COLLISION_MODEL = "outline"
"""A shift's collision model by default (planner and supervisor): the machine's frames (issue 25). The
paper's point model's plans took a frame into the pile on 2 of 20 cycles on the default site and 13 of
20 on the quarry (docs/operation.md); ``--collision-model points`` keeps it."""

SHIFT_TIMING = "free"
"""A shift's planner by default: one free-time solve per half, warm from the last cycle (issue 26);
``--timing fixed`` is the shortest-half search. On the 20-cycle high-fidelity shifts by the outline the
free-time planner delivered 19 of 20 on both sites, none collided, against the search's 20 and 18,
in 52 s and 138 s of wall time against 15-43 min (docs/operation.md)."""


def checked_job(job: ShiftJob) -> ShiftJob:
    """``job`` with its defaults filled in, refused (UserError) when a shift cannot run it."""
    planner = job.planner or PlannerOptions(collision_model=SHIFT_COLLISION_MODEL, timing=SHIFT_TIMING)
    settings = job.settings or CycleSettings()
    # One model for a run: the supervisor guards what the planner kept (a point-model plan takes a frame
    # through the pile's corner, where the outline's supervisor would stop every cycle).
    settings = replace(settings, supervisor=replace(settings.supervisor, collision_model=planner.collision_model))
    job = replace(job, settings=settings, shift=job.shift or ShiftSettings(), planner=planner)
    job.shift.validate()
    # A shift runs on every installed plant: it loads and dumps through the plant's set_payload_until.
    plant_spec(job.plant, "--plant")
    WorkModel(job.scenario, job.settings)  # the truck reachable by the bucket, no bucket that tips the machine
    if job.settings.replan.policy == "start":
        raise UserError(
            "--replan start: every cycle of a shift is planned from the measured pose already; "
            "use deviation (default), cusp or never"
        )
    return job


@dataclass
class ShiftState:
    """What ``shift_state.pkl`` holds: the driver's own state beside the Context's."""

    fingerprint: str
    next_cycle: int
    knots: tuple | None
    snapshot: object
    plan: object
    scenario: object
    identity: dict | None = None
    """:meth:`ShiftJob.identity` of the saved shift, to say which option differs (None in older files)."""
    ahead: CycleRequest | None = None
    """The next cycle's planning request, made before the state was saved (None: plan it from the
    measured pose, as older files did)."""
    clock: float = 0.0
    """Simulated time of the shift when it was saved (s): the Context's, or the last skip's before any cycle ran."""
    last_cycle: object = None
    """The last cycle's plan, the next one's warm start (None in older files: :attr:`plan`, which a return
    to the pile replaces in force)."""


class ShiftBook(Protocol):
    """What a shift books, outside the simulation: the rows and where they and the state are kept."""

    def skipped(self, k: int, t: float, truck: TruckPose, start: np.ndarray, planning: CyclePlan) -> dict:
        """The row of cycle ``k``, which did not plan."""

    def ran(self, k: int, run: CycleRun, planning: CyclePlan, truck: TruckPose, start: np.ndarray) -> dict:
        """The row of cycle ``k``, which ran (called before the loggers are cleared)."""

    def booked(self, k: int, row: dict, state: ShiftState) -> None:
        """Keep ``row`` and then ``state`` (what ``--resume`` continues from)."""


class ShiftLoop(ClosedLoop):
    """The diagram, its Simulator and handles, built at the first cycle that plans."""

    def __init__(self, job: ShiftJob, plan, scenario):
        super().__init__(
            *build_loading_cycle(
                scenario, plan, controller=job.controller, plant=job.plant, settings=job.settings, log_forces=True
            )
        )
        self.watch = WallClockWatch(self.simulator, job.settings.wall_time_guard)
        self.watch.pause()
        self.integrator_config = ExtractSimulatorConfig(self.simulator)
        self.source_ctx = self.systems.source.GetMyMutableContextFromRoot(self.root)

    def start_cycle(self) -> None:
        """A fresh integrator (same configuration) and ``Initialize()``: a cycle starts alike whether the
        shift ran through or was resumed (the integrator's step-size history is not in the Context)."""
        # The configuration carries a start time, which ApplySimulatorConfig writes into the context.
        self.integrator_config.start_time = self.root.get_time()
        ApplySimulatorConfig(self.integrator_config, self.simulator)
        self.watch.pause()  # the planning since the last cycle is not the simulation's
        self.simulator.Initialize()
        self.watch.restart(self.root.get_time())  # each cycle's budget: its own wall and simulated time

    def rest_until(self, t: float) -> None:
        """Let the machine stand, the last plan's end in force, until ``t`` (waiting for a plan): a fresh
        integrator as a cycle's, and the wait's log dropped (it belongs to no cycle's path)."""
        if t <= self.root.get_time():
            return
        self.start_cycle()
        self.watch.pause()  # the wait is not a cycle's budget
        self.advance_to(t)
        self.drain()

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
            self.advance_to(t_end)

    def run_cycle(self, plan: Plan, work: CycleWork) -> CycleRun:
        """Simulate the cycle of ``plan``, in force already: loaded and the boom lifting as the machine
        leaves, dumped and the boom lowering when half 0 of the plan in force ends, to its end."""
        t_c = plan.t0
        plant = self.systems.plant
        plant.set_payload_mass(self.plant_ctx, work.fill.payload_kg)
        self.set_payload(math.inf)  # loaded at the pile, as the machine leaves
        plant.set_boom_target(self.plant_ctx, work.dump_angle)
        self.start_cycle()
        wall0 = time.perf_counter()
        self.advance_while(lambda p: p.half_end(0))
        t_arrive = self.root.get_time()
        self.set_payload(t_arrive)  # dumped at the unloading pose
        plant.set_boom_target(self.plant_ctx, work.carry_angle)  # lowered on the way back
        self.advance_while(lambda p: p.end_time)
        t_end = self.root.get_time()
        s = self.systems
        result = collect_result(s, self.root, sim_time_s=t_end - t_c, wall_time_s=time.perf_counter() - wall0)
        result = stops_of_cycle(result, t_c)
        forces = np.array(s.force_log.FindLog(self.root).data().T) if s.force_log is not None else None
        return CycleRun(result, forces, s.source.plan_in_force(self.source_ctx), t_c, t_end, work, t_arrive)

    def drive(self, plan: Plan, scenario) -> tuple[RunResult, np.ndarray | None]:
        """Put ``plan`` (starting now: a return to the pile or the standstill while it is planned,
        :mod:`.recovery`) in force on ``scenario`` and drive it to its end, as it stands (empty, the boom
        where it is): what the loggers held of it and its forces (as :attr:`CycleRun.forces`), which are
        then cleared."""
        self.drain()  # the cycle's log is in its row's result already (copies)
        t0 = self.root.get_time()
        self.systems.source.begin_cycle(self.source_ctx, plan, scenario)
        self.start_cycle()
        wall0 = time.perf_counter()
        self.advance_while(lambda p: p.end_time)
        s = self.systems
        result = collect_result(
            s, self.root, sim_time_s=self.root.get_time() - t0, wall_time_s=time.perf_counter() - wall0
        )
        forces = np.array(s.force_log.FindLog(self.root).data().T) if s.force_log is not None else None
        self.drain()
        return stops_of_cycle(result, t0), forces

    def drain(self) -> None:
        s = self.systems
        for sink in (s.state_log, s.speed_log, s.command_log, s.reference_log, s.step_log, s.stop_log, s.force_log):
            if sink is not None:
                sink.FindMutableLog(self.root).Clear()
        s.source.drain(self.source_ctx)
        s.tracker.drop_wall_times(before=self.root.get_time())  # the side log of the steps drained

    def state(self, fingerprint: str, next_cycle: int, knots, identity: dict, ahead, last_cycle) -> ShiftState:
        source = self.systems.source
        return ShiftState(
            fingerprint,
            next_cycle,
            knots,
            take_snapshot(self.root),
            source.plan_in_force(self.source_ctx),
            source.source_state(self.source_ctx).scenario,
            identity,
            ahead,
            self.root.get_time(),
            last_cycle,
        )


def drive_shift(job: ShiftJob, book: ShiftBook, saved: ShiftState | None = None, *, progress=None) -> None:
    """Run the cycles of ``job`` (:func:`checked_job`) from the first, or from ``saved``'s next one, each
    booked in ``book`` (module docstring); ``progress``: a callable taking a line when a plan is started."""
    loop, knots, first, ahead, clock = None, None, 0, None, 0.0
    model = WorkModel(job.scenario, job.settings)
    if saved is not None:
        first, knots, ahead, clock = saved.next_cycle, saved.knots, saved.ahead, saved.clock
        if saved.snapshot is not None:
            loop = ShiftLoop(job, saved.plan, saved.scenario)
            restore_snapshot(loop.root, saved.snapshot)
    n = len(job.trucks)

    def started(k: int, where: str) -> None:
        if progress:
            progress(f"cycle {k + 1}/{n}: planning {where}")

    def measured() -> tuple[float, np.ndarray]:
        return loop.measured() if loop is not None else (clock, initial_state(job.scenario, job.settings))

    def warm_start(plan):
        # The free-time planner starts from the last cycle's plan (the search has its knot hint instead).
        return plan if getattr(job.planner, "timing", "fixed") == "free" else None

    last = (saved.last_cycle or saved.plan) if saved is not None else None

    def from_here(k: int) -> CycleRequest:
        t, x = measured()
        return CycleRequest(
            k, job.trucks[k], tuple(map(float, x)), t, knots, True, warm_start(last), model.min_duration_s
        )

    with ShiftPlanner(job.scenario, job.planner, job.shift, workers=job.plan_workers, on_start=started) as planner:
        if first < n:
            planner.submit(ahead if ahead is not None else from_here(first))
        for k in range(first, n):
            truck = job.trucks[k]
            due, _ = measured()
            done = planner.result()
            cp, t_start = _timed(job, k, done, due)
            ahead = None
            if cp.plan is None:
                if loop is not None:
                    loop.rest_until(t_start)  # the machine stands where it is until the planner gives up
                clock = t_start
                _, x = measured()
                row = book.skipped(k, due, truck, x, cp)
            else:
                knots, last = cp.knots, cp.plan
                if loop is None:
                    # Where the machine stands before there is a loop (the site's start): the new loop's
                    # plant would report its own default, the origin, which only the default site's
                    # loading pose is (the quarry's first cycle started 11 m from its plan until 2026-12-24).
                    _, x = measured()
                    loop = ShiftLoop(job, cp.plan, cp.scenario)
                    loop.systems.plant.set_initial_state(loop.plant_ctx, x, 0.0)
                    loop.root.SetTime(t_start)  # it stood at rest while the first plan was made
                else:
                    loop.rest_until(t_start)
                    loop.systems.source.begin_cycle(loop.source_ctx, cp.plan, cp.scenario)
                _, x = measured()
                if job.shift.plan_ahead and k + 1 < n:
                    # Planned while this cycle is driven, from where its plan ends (the loading pose).
                    end = tuple(map(float, cp.plan.halves[-1].x[-1]))
                    ahead = CycleRequest(
                        k + 1, job.trucks[k + 1], end, t_start, knots, False, warm_start(last), model.min_duration_s
                    )
                    planner.submit(ahead)
                run = loop.run_cycle(cp.plan, model.cycle(k))
                run.recovery = return_if_short(loop, job, run.final, cp.scenario)
                row = book.ran(k, run, cp, truck, x)
                loop.drain()
                clock = loop.root.get_time()
                if ahead is not None and run.recovery is not None and run.recovery.status != "done":
                    # The plan made ahead starts at the loading pose, which the machine did not get back
                    # to: the next cycle is planned from where it stands (the plan ahead is dropped).
                    planner.result()
                    ahead = None
            if ahead is None and k + 1 < n:
                ahead = from_here(k + 1)
                planner.submit(ahead)
            fingerprint, identity = job.fingerprint(k + 1), job.identity(k + 1)
            book.booked(
                k,
                row,
                loop.state(fingerprint, k + 1, knots, identity, ahead, last)
                if loop is not None
                else ShiftState(fingerprint, k + 1, knots, None, None, None, identity, ahead, clock, last),
            )


def _timed(job: ShiftJob, k: int, done, due: float) -> tuple[CyclePlan, float]:
    """The cycle's plan on its timeline and when it starts: when it is due, or when its plan is available
    (its request's time plus the stated latency, :func:`~wl_drake.planning.cycle_latency_s`) if later. The
    wait is rounded up to whole planner periods, so that the plan's knots stay on the trackers' sample grid."""
    latency = cycle_latency_s(job.shift, job.settings.seed, k, done.tries)
    available = done.request.t_request + latency
    t_start = due
    if available > due:
        Ts = job.scenario.planner.Ts
        t_start = due + Ts * math.ceil((available - due) / Ts - 1e-9)
    return retimed(done.planning, t_start, t_start - due, latency), t_start
