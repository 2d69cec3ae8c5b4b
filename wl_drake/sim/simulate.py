"""Simulating one loading cycle with Drake's ``Simulator``: the initial state, the run, the logs.

The machine starts at rest at the loading pose moved by the settings' offsets; the logs of the
diagram's loggers (true state and speed, commands, reference, the tracker's steps) come back
as one :class:`RunResult`. An integrator failure becomes a one-line :class:`SimulationError`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, EventStatus

from wl_drake.control import STOP_FIELDS, STOP_REASONS, SafeStop, step_records
from wl_drake.errors import SimulationError, raise_if_interrupted
from wl_drake.planning import Plan
from wl_drake.sim.builder import CycleSystems, initial_state
from wl_drake.sim.settings import CycleSettings, WallTimeGuard


@dataclass
class RunResult:
    """Logged signals of one closed-loop run (uniform rate ``log_period``)."""

    t: np.ndarray
    x: np.ndarray
    """True state (K, 4)."""
    speed: np.ndarray
    """True speed (K,)."""
    u_cmd: np.ndarray
    """Tracker command [v_ref, gdot_cmd] (K, 2)."""
    x_ref: np.ndarray
    """Held plan reference (K, 4)."""
    step_times: np.ndarray
    """Wall time (s) of each tracker update, measured outside the Context (the tracker's side log)."""
    step_success: np.ndarray
    step_status: list
    step_injected: np.ndarray
    step_t: np.ndarray
    step_u: np.ndarray
    """Command applied at each tracker step (S, 2)."""
    wall_time_s: float
    sim_time_s: float
    sensor_dropouts: int = 0
    """Measurement samples lost and held (fault injection)."""
    safe_stop_t: float = math.nan
    """Time of the supervisor's stop (s); NaN when it did not stop (or was off)."""
    safe_stop_pose: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    """Measured [x_r, y_r, theta, gamma] at the stop."""
    safe_stop_clearance_m: float = math.nan
    """The predicted clearance that triggered the stop (m)."""
    safe_stop_reason: str = ""
    """Why the supervisor stopped; empty when it did not (or a replan released the stop)."""
    safe_stops: list = field(default_factory=list)
    """Every stop of the run (:class:`~wl_drake.control.SafeStop`), released ones included."""
    replans: list = field(default_factory=list)
    """Every replan (:class:`~wl_drake.control.ReplanRecord`)."""
    plan_revisions: list = field(default_factory=list)
    """(time put in force, Plan) of every plan in force, the initial plan first; empty: one plan."""

    @property
    def safe_stopped(self) -> bool:
        return bool(self.safe_stop_reason)


def simulate_cycle(
    diagram: Diagram,
    systems: CycleSystems,
    scenario,
    plan: Plan,
    settings: CycleSettings | None = None,
    *,
    t_final: float | None = None,
    progress=None,
) -> RunResult:
    """Run the cycle from the offset loading pose, at rest; returns the logs."""
    settings = settings or CycleSettings()
    t_final = plan.end_time if t_final is None else t_final
    loop = ClosedLoop(diagram, systems)
    x0 = initial_state(scenario, settings)
    systems.plant.set_initial_state(loop.plant_ctx, x0, 0.0)
    loop.simulator.Initialize()
    wall0 = time.perf_counter()
    loop.watch = WallClockWatch(loop.simulator, settings.wall_time_guard)
    chunk = max((plan.end_time - plan.t0) / 8, 1.0)
    t = 0.0
    while t < t_final - 1e-12:
        t = min(t + chunk, t_final)
        loop.advance_to(t, t_final)
        if progress:
            progress(t, t_final)
    return collect_result(systems, loop.root, sim_time_s=float(t_final), wall_time_s=time.perf_counter() - wall0)


class ClosedLoop:
    """A built loading-cycle diagram in one Simulator, with the root and plant contexts the drivers
    read: :func:`simulate_cycle` runs one cycle in it, a shift (:mod:`wl_drake.sim.shift`) many."""

    def __init__(self, diagram: Diagram, systems: CycleSystems):
        self.diagram, self.systems = diagram, systems
        self.simulator = Simulator(diagram)
        self.root = self.simulator.get_mutable_context()
        self.plant_ctx = systems.plant.GetMyMutableContextFromRoot(self.root)
        self.watch: WallClockWatch | None = None
        """The wall-time guard of the Simulator, set by the driver when its clock starts."""

    def advance_to(self, t: float, t_final: float | None = None) -> None:
        """:func:`advance` this loop's Simulator to ``t``, under its :attr:`watch`."""
        advance(self.simulator, self.systems, t, t_final, watch=self.watch)


class WallClockWatch:
    """The :class:`~wl_drake.sim.settings.WallTimeGuard` of a Simulator: its monitor, called after every
    step, ends the run (``EventStatus.Failed``) once the wall time since :meth:`restart` exceeds the
    guard's budget for the simulated time since then. It reads the clock and never changes a step."""

    def __init__(self, simulator: Simulator, guard: WallTimeGuard):
        self.guard = guard
        self.tripped = ""
        """Why the run was ended; empty while it runs within its budget."""
        self.restart(simulator.get_context().get_time())
        if guard.enabled:
            simulator.set_monitor(self._check)

    def restart(self, t: float) -> None:
        """Count the budget from now and from simulated time ``t`` (a shift's next cycle)."""
        self.wall0, self.t0, self.tripped, self.paused = time.perf_counter(), t, "", False

    def pause(self) -> None:
        """No checks until :meth:`restart` (a shift plans between cycles, and ``Initialize()`` calls the monitor)."""
        self.paused = True

    def _check(self, context):
        if self.paused:
            return None
        simulated = context.get_time() - self.t0
        wall = time.perf_counter() - self.wall0
        if wall <= self.guard.budget_s(simulated):
            return None
        self.tripped = (
            f"it fell behind the wall clock: {wall:.3g} s of wall time for {simulated:.3g} s simulated, "
            f"over the budget of {self.guard.floor_s:g} s + {self.guard.factor:g} x simulated time "
            f"(settings wall_time_guard; a setting that makes the integrator crawl, such as a stiff "
            f"gain or a tiny time constant?)"
        )
        return EventStatus.Failed(None, "wall-time budget exceeded")


def advance(
    simulator: Simulator,
    systems: CycleSystems,
    t: float,
    t_final: float | None = None,
    *,
    watch: WallClockWatch | None = None,
) -> None:
    """``AdvanceTo(t)``; an integrator failure, or the ``watch``'s wall-time guard, becomes a
    :class:`SimulationError` saying where (``t_final``: the end of the run, for the message)."""
    plant = systems.plant
    try:
        # A plant that changes its model between steps (the multibody payload) steps the simulator itself.
        plant.advance_to(simulator, t)
    except RuntimeError as e:
        raise_if_interrupted()  # an interrupt that a Python callback's wrapper turned into a RuntimeError
        if watch is not None and watch.tripped:
            raise SimulationError(
                f"the simulation was ended at t = {simulator.get_context().get_time():.2f} s of "
                f"{t if t_final is None else t_final:.1f} s: {watch.tripped}"
            ) from None
        # Drake's integrator gives up when the plant's state runs away; say where, and how
        # the tracker was doing, instead of a traceback from inside the Simulator.
        recs = step_records(systems.step_log.FindLog(simulator.get_context()))
        failed = sum(not r.success for r in recs)
        first = str(e).split(". ")[0]
        raise SimulationError(
            f"the simulation stopped at t = {simulator.get_context().get_time():.2f} s of "
            f"{t if t_final is None else t_final:.1f} s: {first}; the tracker had {failed} failed steps of {len(recs)}"
        ) from e


def collect_result(systems: CycleSystems, ctx, *, sim_time_s: float, wall_time_s: float) -> RunResult:
    """The :class:`RunResult` of what the loggers and the plan source hold in the root context ``ctx``
    (a shift clears them after each cycle: this is then the cycle's record)."""

    def data(sink):
        # Copies: a log's arrays are views of its buffer, which a shift clears and refills.
        lg = sink.FindLog(ctx)
        return np.array(lg.sample_times()), np.array(lg.data().T)

    t_log, x = data(systems.state_log)
    _, v = data(systems.speed_log)
    _, u = data(systems.command_log)
    _, xr = data(systems.reference_log)
    recs = step_records(systems.step_log.FindLog(ctx))
    return RunResult(
        t=t_log,
        x=x,
        speed=v[:, 0],
        u_cmd=u,
        x_ref=xr,
        step_times=systems.tracker.step_wall_times([r.t for r in recs]),
        step_success=np.array([r.success for r in recs], dtype=bool),
        step_status=[r.status for r in recs],
        step_injected=np.array([r.injected for r in recs], dtype=bool),
        step_t=np.array([r.t for r in recs]),
        step_u=np.array([r.u for r in recs]).reshape(-1, 2),
        wall_time_s=wall_time_s,
        sim_time_s=sim_time_s,
        sensor_dropouts=(
            systems.sensor_dropout.dropouts(systems.sensor_dropout.GetMyContextFromRoot(ctx))
            if systems.sensor_dropout is not None
            else 0
        ),
        **_stop_fields(systems, ctx),
    )


def _stop_fields(systems: CycleSystems, ctx) -> dict:
    fields = {}
    source_ctx = systems.source.GetMyContextFromRoot(ctx)
    fields["replans"] = systems.source.replans(source_ctx)
    revisions = systems.source.revisions(source_ctx)
    fields["plan_revisions"] = revisions if len(revisions) > 1 else []
    if systems.supervisor is None:
        return fields
    log = systems.stop_log.FindLog(ctx).data().T if systems.stop_log is not None else np.zeros((0, len(STOP_FIELDS)))
    stops, seen = [], set()
    for row in log:
        if row[0] > 0.5 and row[1] not in seen:
            seen.add(row[1])
            stops.append(
                SafeStop(float(row[1]), tuple(float(a) for a in row[2:6]), float(row[6]), STOP_REASONS[int(row[7])])
            )
    stop = systems.supervisor.safe_stop(systems.supervisor.GetMyContextFromRoot(ctx))
    if stop is not None and stop.t not in seen:
        stops.append(stop)
    fields["safe_stops"] = stops
    if stop is None:
        return fields
    return {
        **fields,
        "safe_stop_t": stop.t,
        "safe_stop_pose": np.array(stop.pose),
        "safe_stop_clearance_m": stop.predicted_clearance_m,
        "safe_stop_reason": stop.reason,
    }
