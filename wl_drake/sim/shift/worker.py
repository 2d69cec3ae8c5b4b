r"""Where a shift's cycles are planned (issue 26): in this process, or in a worker process beside it.

The planner's constraints are Python callbacks, which hold the GIL, so planning beside the simulation
needs a second process, not a thread. :class:`PlanWorker` is one process started afresh (a new
interpreter: nothing of this process's Drake objects or threads is copied into it, as ``fork`` would)
that plans one :class:`~wl_drake.planning.CycleRequest` at a time
(:func:`~wl_drake.planning.plan_requested_cycle`) while the driver simulates; :class:`InlinePlanner`
plans the same request in this process when its plan is asked for. The plan is a function of the
request alone, so both give the same shift. :class:`ShiftPlanner` sends a request planned ahead (while
a cycle is driven) to the worker, started when the first such request comes, and plans a request from
the measured pose here: the machine stands then, and there is nothing to plan beside.

Interrupts (:mod:`wl_drake.errors`): the worker is started with SIGINT ignored (a Ctrl-C goes to the
whole process group; the shift's process handles it) and SIGTERM at its default (it ends at once).
Leaving the ``with`` block, however it is left, terminates the worker and waits for it, so no process
outlives the shift; on Linux the worker also ends if the shift's process is killed (its parent-death
signal). A worker that ended by an interrupt signal before this process saw its own raises
:class:`~wl_drake.errors.Interrupted` here, not an error.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from multiprocessing.connection import Connection

from wl_drake.errors import INTERRUPT_SIGNALS, Interrupted, raise_if_interrupted
from wl_drake.planning import CycleRequest, RequestedPlan, plan_requested_cycle

JOIN_S = 30.0
"""How long the shift waits for a terminated worker to end before it kills it (s): a guard, not a delay."""
_PR_SET_PDEATHSIG = 1
"""prctl(2)'s option: the signal a process receives when its parent ends (Linux)."""


class InlinePlanner:
    """Plans each request in this process when :meth:`result` is called (no worker; no progress line, as
    before the worker: the cycle's own line follows)."""

    def __init__(self, scenario, cfg, settings, on_start=None):
        self.args = (scenario, cfg, settings)
        self.on_start, self.pending = on_start, None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.pending = None

    def submit(self, request: CycleRequest) -> None:
        self.pending = request

    def result(self) -> RequestedPlan:
        request, self.pending = self.pending, None
        scenario, cfg, settings = self.args
        wall0 = time.perf_counter()
        done = plan_requested_cycle(scenario, request, cfg=cfg, settings=settings)
        done.planning.blocked_wall_s = time.perf_counter() - wall0
        return done


def _serve(conn) -> None:
    """The worker's loop: the planner's arguments first, then a request in, ``("started", k)`` and then
    ``("done", RequestedPlan)`` (or ``("error", text)``) out, until ``None`` or the connection closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    try:
        scenario, cfg, settings = conn.recv()
    except _GONE:
        return
    while True:
        try:
            request = conn.recv()
        except _GONE:
            return
        if request is None:
            return
        if not _send(conn, ("started", request.k)):
            return
        try:
            done = plan_requested_cycle(scenario, request, cfg=cfg, settings=settings)
        except Exception:  # noqa: BLE001 - any failure goes back to the shift, which reports it
            if not _send(conn, ("error", traceback.format_exc(limit=8))):
                return
            continue
        if not _send(conn, ("done", done)):
            return


def _send(conn, message) -> bool:
    """Send ``message`` to the shift; False when the shift has gone (it closed the connection on an
    interrupt while this plan was being made): the worker then ends quietly, the shift reports."""
    try:
        conn.send(message)
    except _GONE:
        return False
    return True


_GONE = (EOFError, BrokenPipeError, ConnectionResetError)
"""What the connection raises once the shift's end of it is closed."""


class PlanWorker:
    """One worker process that plans the shift's requests (module docstring).

    Started as ``python -m wl_drake.sim.shift.worker FD`` (a fresh interpreter, as multiprocessing's
    ``spawn`` would give, but without its resource-tracker process, which would outlive the shift by
    a moment), talking over one end of a socket pair wrapped in a
    :class:`multiprocessing.connection.Connection` (pickled messages)."""

    def __init__(self, scenario, cfg, settings, on_start=None):
        self.args, self.on_start = (scenario, cfg, settings), on_start
        self.proc = self.conn = None
        self.pid = None

    def __enter__(self):
        ours, theirs = socket.socketpair()
        # Started with SIGINT ignored, which the new interpreter keeps (Python installs its handler only
        # over the default): a Ctrl-C while it imports would print its traceback otherwise. Its stdout
        # is not ours (a solver's banner); its stderr is (a crash says why).
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", __name__, str(theirs.fileno())],
                pass_fds=[theirs.fileno()],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
            )
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
            theirs.close()
        self.conn = Connection(ours.detach())
        self.pid = self.proc.pid
        self.conn.send(self.args)
        raise_if_interrupted()
        return self

    def __exit__(self, *exc) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.conn.close()
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(JOIN_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.proc.wait()

    def submit(self, request: CycleRequest) -> None:
        try:
            self.conn.send(request)
        except OSError:
            self._ended()

    def _ended(self):
        """The worker is gone: an interrupt if one ended it (or this process), else an error."""
        raise_if_interrupted()
        try:
            code = self.proc.wait(JOIN_S)
        except subprocess.TimeoutExpired:
            code = None
        if code is not None and -code in INTERRUPT_SIGNALS:
            raise Interrupted(-code) from None  # the signal reached the worker first
        raise RuntimeError(f"the planning worker ended unexpectedly (exit code {code})") from None

    def result(self) -> RequestedPlan:
        """The plan of the request in flight, waiting for it; the wall time waited in its ``blocked_wall_s``."""
        wall0 = time.perf_counter()
        while True:
            try:
                kind, value = self.conn.recv()
            except (EOFError, OSError):
                self._ended()
            if kind == "started":
                if self.on_start:
                    self.on_start(value, f"in the worker (pid {self.pid})")
                continue
            if kind == "error":
                raise RuntimeError(f"the planning worker failed:\n{value}")
            value.planning.blocked_wall_s = time.perf_counter() - wall0
            return value


class ShiftPlanner:
    """The shift's planner (module docstring): one request in flight at a time."""

    def __init__(self, scenario, cfg, settings, *, workers: int, on_start=None):
        self.inline = InlinePlanner(scenario, cfg, settings, on_start)
        self.args, self.workers, self.on_start = (scenario, cfg, settings), workers, on_start
        self.worker: PlanWorker | None = None
        self.in_flight = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self.worker is not None:
            self.worker.__exit__(*exc)

    def submit(self, request: CycleRequest) -> None:
        if self.workers > 0 and not request.measured:
            if self.worker is None:
                self.worker = PlanWorker(*self.args, self.on_start)
                self.worker.__enter__()
            self.in_flight = self.worker
        else:
            self.in_flight = self.inline
        self.in_flight.submit(request)

    def result(self) -> RequestedPlan:
        return self.in_flight.result()


if __name__ == "__main__":
    _serve(Connection(int(sys.argv[1])))
