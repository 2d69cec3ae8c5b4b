"""Carrying out a sweep's runs: serially in this process, or in parallel on ``dask.distributed``.

:func:`~wl_drake.analysis.sweep.runner.run_sweep` hands over the tasks and a callback that takes
each run's row as the run ends. Parallel: a local cluster of one single-threaded worker
process per core, or an existing scheduler. The plan is made once in the client and scattered to
the workers; each task (:func:`~wl_drake.analysis.sweep.rows.run_task`) builds its own diagram.
``workers=0`` runs serially in this process. On a Ctrl-C the local workers end quietly (they
ignore SIGINT, see :func:`_forkserver_ignoring_sigint`) and the cluster is closed. This module is
also the local workers' Dask preload (:func:`dask_setup`).
"""

from __future__ import annotations

import logging
import multiprocessing.forkserver
import os
import signal
import threading

from wl_drake.analysis.sweep.rows import _one_line, crashed_row, run_task
from wl_drake.errors import UserError, raise_if_interrupted
from wl_drake.store.outputs import deferred_interrupts


def run_serial(tasks, scenario, plan, on_row) -> None:
    for task in tasks:
        on_row(run_task(task, scenario, plan))


def dask_setup(worker) -> None:
    """Preload of the local cluster's workers (Dask calls it by this name): no log lines from
    the worker's own machinery (a cancelled task on Ctrl-C, a slow event loop while a run holds
    the GIL, a heartbeat to a scheduler that an interrupt already ended: an ERROR with its traceback
    on stderr, seen once in CI after a Ctrl-C); a run that fails is a ``crashed`` row, with its
    error, and a lost worker is the scheduler's to report."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _forkserver_ignoring_sigint() -> None:
    """Start multiprocessing's fork server with SIGINT ignored (in this process only while it starts).

    A Ctrl-C at a terminal goes to the whole process group, workers included, and a worker
    that takes it prints its own KeyboardInterrupt traceback. A process started with SIGINT
    ignored keeps it ignored (Python and asyncio install their handlers only over the
    defaults), and the fork server hands its disposition on to every worker it forks, restarts
    included; this process keeps its handler and closes the cluster. (A Ctrl-C in the few
    milliseconds the fork server takes to start is lost.)
    """
    if threading.current_thread() is not threading.main_thread():
        multiprocessing.forkserver.ensure_running()
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)


def _start_local_cluster(LocalCluster, workers: int | None, started: list) -> None:
    """Start a local cluster and append it to ``started`` (for the caller to close, also when
    a Ctrl-C arrived meanwhile: it is raised once the cluster is up and in ``started``)."""
    _forkserver_ignoring_sigint()
    with deferred_interrupts():
        # Loopback only; the scheduler's HTTP server (dashboard) on any free port, so that
        # two sweeps on one machine don't clash on 8787.
        started.append(
            LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=":0",
                preload=[__name__],
            )
        )


def run_dask(tasks, scenario, plan, on_row, *, workers: int | None, scheduler: str | None) -> None:
    try:
        # Deferred: distributed is slow to import, and serial sweeps and every other command don't need it.
        import dask  # Deferred: as distributed (which brings it)
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UserError(
            "parallel sweeps need dask.distributed (pip install 'dask[distributed]'), "
            "or pass --workers 0 to run serially"
        ) from None
    local = []  # the local cluster, once started
    dask_log = logging.getLogger("distributed")
    level = dask_log.level
    # For the whole run, so that a worker the nanny restarts is forked by the same server.
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        try:
            if scheduler:
                try:
                    client = Client(scheduler, timeout="15s")
                except (OSError, TimeoutError, ValueError) as e:
                    raise UserError(f"--scheduler {scheduler}: cannot connect ({_one_line(e, 200)})") from None
            else:
                _start_local_cluster(LocalCluster, workers, local)
                client = Client(local[0])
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
                            raise_if_interrupted()
                            row = crashed_row(task, f"{type(e).__name__}: {e}")
                        on_row(row)
                except BaseException:
                    # Interrupted: the scheduler's and nannies' notes about the lost tasks are noise.
                    dask_log.setLevel(logging.CRITICAL)
                    raise
                finally:
                    # Don't leave tasks running on a shared cluster (a local one is closed below).
                    if futures and not local:
                        client.cancel(list(futures))
        finally:
            try:
                for cluster in local:
                    with deferred_interrupts():  # a second Ctrl-C must not leave it half closed
                        cluster.close()
            finally:
                dask_log.setLevel(level)
