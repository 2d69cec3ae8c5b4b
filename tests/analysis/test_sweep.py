"""Monte Carlo sweeps (:mod:`wl_drake.analysis.sweep`) and fault tolerance of the trackers.

The sweep's contract: the draws are a pure function of (seed, run index), the same for every
controller and on resume; each (controller, run) pair is one row of sweep.csv, written as it
finishes; a run that raises is a ``crashed`` row, never the end of the sweep; ``--resume``
adds only the missing runs and refuses a sweep made otherwise. The tests use the kinematic
plant and n <= 3 (its runs are short); the fault tests use the high-fidelity plant.
"""

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest

from wl_drake import cli
from wl_drake.analysis import run_cycle, sweep
from wl_drake.analysis.sweep import rows as sweep_rows
from wl_drake.control import CONTROLLERS
from wl_drake.plants import HighFidelityParams
from wl_drake.sim import CycleSettings

pytestmark = pytest.mark.system


@pytest.fixture(scope="module")
def scenario(default_scenario):
    return default_scenario


@pytest.fixture(scope="module")
def plan(default_plan):
    return default_plan


@pytest.fixture(scope="module")
def plan_file(default_plan_file):
    return default_plan_file


def _sweep(out, plan_file, *extra, n=2, controllers=("lpv", "lti")):
    return cli.main(
        [
            "sweep",
            "--n",
            str(n),
            "--controllers",
            *controllers,
            "--plant",
            "kinematic",
            "--plan",
            plan_file,
            "--out",
            str(out),
            "--quiet",
            *extra,
        ]
    )


def _check_summary(out, controllers, runs):
    doc = json.loads((out / "summary.json").read_text())  # strict JSON: no NaN/Infinity
    assert list(doc["controllers"]) == list(controllers)
    for c in controllers:
        s = doc["controllers"][c]
        assert s["runs"] == runs and s["crashed"] == 0 and s["finished"] == runs
        e = s["mean_abs_tracking_error_m"]
        assert 0.0 <= e["mean"] <= e["p95"] <= e["worst"]
        for key in ("solver_failures", "diverged", "collided", "collision_samples"):
            assert isinstance(s[key], int) and s[key] >= 0
    assert (out / "sweep.png").stat().st_size > 0
    return doc


# ---------------------------------------------------------------------------
# Draws
# ---------------------------------------------------------------------------


def test_draws_are_prefix_stable_and_inside_their_ranges():
    """Run i's draw depends on (seed, i) only: extending a sweep keeps the runs already made."""
    nominal = HighFidelityParams()
    long, short = sweep.draw_runs(50, 7), sweep.draw_runs(3, 7)
    assert long[:3] == short
    assert sweep.draw_runs(3, 8) != short
    r = sweep.SweepRanges()
    for d in long:
        assert abs(d.lateral_offset_m) <= r.lateral_offset_m
        assert abs(d.heading_offset_rad) <= r.heading_offset_rad
        assert abs(d.payload_mass_kg / nominal.mass.payload_mass - 1) <= r.payload_fraction
        assert abs(d.traction_time_constant_s / nominal.drivetrain.traction_time_constant - 1) <= r.lag_fraction
        assert abs(d.steering_time_constant_s / nominal.steering.time_constant - 1) <= r.lag_fraction
        assert d.seed >= 0
    # 50 uniform draws on [-a, a] span most of it (P(all in the middle half) = 2^-50).
    lat = [d.lateral_offset_m for d in long]
    assert max(lat) > 0.5 and min(lat) < -0.5
    assert len({d.seed for d in long}) == 50


def test_draw_settings_reach_the_highfidelity_plant():
    d = sweep.draw_runs(1, 0)[0]
    nominal = HighFidelityParams()
    base = CycleSettings(highfidelity=replace(nominal, mass=replace(nominal.mass, rear_body_mass=12_000.0)))
    s = d.settings(base)
    assert (s.lateral_offset, s.heading_offset, s.seed) == (d.lateral_offset_m, d.heading_offset_rad, d.seed)
    params = sweep.nominal_params(s)
    assert params.mass.payload_mass == d.payload_mass_kg
    assert params.mass.rear_body_mass == 12_000.0  # the rest of the base parameters kept
    assert params.drivetrain.traction_time_constant == d.traction_time_constant_s
    assert params.steering.time_constant == d.steering_time_constant_s
    assert base.highfidelity.mass.payload_mass == nominal.mass.payload_mass  # not mutated


# ---------------------------------------------------------------------------
# Serial sweeps and resume
# ---------------------------------------------------------------------------


@pytest.mark.slow  # 8 s of CPU: four closed loops and the figure
def test_serial_sweep_writes_rows_summary_and_figure(tmp_path, plan_file):
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--workers", "0") == 0
    rows = sweep.read_rows(out / "sweep.csv")
    assert sorted((r["controller"], r["run"]) for r in rows) == [("lpv", 0), ("lpv", 1), ("lti", 0), ("lti", 1)]
    draws = sweep.draw_runs(2, 0)
    for r in rows:  # the same draw for every controller, read back exactly
        for c in sweep.DRAW_COLUMNS:
            assert r[c] == getattr(draws[r["run"]], c)
        assert r["status"] == "completed" and r["finite"] and r["error"] is None
    _check_summary(out, ["lpv", "lti"], 2)
    cfg = json.loads((out / "sweep_config.json").read_text())
    assert (cfg["seed"], cfg["n"], cfg["plant"]) == (0, 2, "kinematic")


@pytest.mark.slow  # 7 s
def test_resume_adds_only_missing_runs_and_refuses_another_sweep(tmp_path, plan_file, capsys):
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--workers", "0") == 0
    before = sweep.read_rows(out / "sweep.csv")
    # Without --resume an existing sweep is never overwritten.
    assert _sweep(out, plan_file, "--workers", "0") == 2
    assert "--resume" in capsys.readouterr().err
    assert _sweep(out, plan_file, "--workers", "0", "--resume", n=3) == 0
    after = sweep.read_rows(out / "sweep.csv")
    assert after[:4] == before  # wall times included: the finished runs were not redone
    assert sorted((r["controller"], r["run"]) for r in after[4:]) == [("lpv", 2), ("lti", 2)]
    _check_summary(out, ["lpv", "lti"], 3)
    assert json.loads((out / "sweep_config.json").read_text())["n"] == 3
    # Resuming a finished sweep runs nothing.
    assert _sweep(out, plan_file, "--workers", "0", "--resume", n=3) == 0
    assert len(sweep.read_rows(out / "sweep.csv")) == 6
    capsys.readouterr()
    for extra, what in ((["--seed", "1"], "--seed"), (["--horizon", "5"], "settings")):
        assert _sweep(out, plan_file, "--workers", "0", "--resume", *extra, n=3) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("wl-drake: error: --resume:") and what in err[0]
    assert len(sweep.read_rows(out / "sweep.csv")) == 6


def test_resume_after_a_kill_mid_row_redoes_that_row(tmp_path, plan_file):
    """A sweep killed while writing leaves a partial last line: resume cuts it and reruns the pair."""
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--workers", "0", controllers=("lpv",)) == 0
    text = (out / "sweep.csv").read_text()
    (out / "sweep.csv").write_text(text[: len(text) - 40])
    assert [r["run"] for r in sweep.read_rows(out / "sweep.csv")] == [0]
    assert _sweep(out, plan_file, "--workers", "0", "--resume", controllers=("lpv",)) == 0
    rows = sweep.read_rows(out / "sweep.csv")
    assert [r["run"] for r in rows] == [0, 1] and rows[1]["status"] == "completed"


def test_a_crashing_run_is_recorded_and_the_sweep_goes_on(tmp_path, scenario, plan, monkeypatch):
    real = sweep_rows.run_cycle
    bad_seed = sweep.draw_runs(2, 0)[1].seed

    def flaky(scenario, plan, *, settings, **kw):
        if settings.seed == bad_seed:
            raise RuntimeError("solver exploded\nsecond line")
        return real(scenario, plan, settings=settings, **kw)

    monkeypatch.setattr(sweep_rows, "run_cycle", flaky)  # where run_task looks it up
    doc = sweep.run_sweep(
        scenario, plan, out=tmp_path, n=3, controllers=["lpv"], plant="kinematic", workers=0, quiet=True
    )
    rows = sweep.read_rows(tmp_path / "sweep.csv")
    # The runs beside the crash finish as their draws do (the outline supervisor may stop a large offset).
    assert [r["run"] for r in rows] == [0, 1, 2] and rows[1]["status"] == "crashed"
    assert all(rows[i]["status"] in ("completed", "safe_stopped") for i in (0, 2)), rows
    assert rows[1]["error"] == "RuntimeError: solver exploded second line"
    s = doc["controllers"]["lpv"]
    assert (s["runs"], s["finished"], s["crashed"]) == (3, 2, 1)
    assert s["crash_errors"] == [rows[1]["error"]]
    json.loads((tmp_path / "summary.json").read_text())


@pytest.mark.parametrize(
    "args, message", [(["--controllers", "lpv", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--scheduler")]
)
def test_sweep_argument_conflicts_exit_2(tmp_path, plan_file, capsys, args, message):
    assert cli.main(["sweep", "--n", "1", "--plan", plan_file, "--out", str(tmp_path), "--quiet", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


# ---------------------------------------------------------------------------
# Dask: a local cluster, and an existing scheduler + worker started as subprocesses
# ---------------------------------------------------------------------------


@pytest.mark.slow  # 9 s: starts a local Dask cluster
def test_local_cluster_sweep(tmp_path, plan_file):
    """The default path: a LocalCluster of worker processes (here 2, one per core on CI)."""
    pytest.importorskip("distributed")
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--workers", "2", controllers=("lpv", "lti")) == 0
    assert len(sweep.read_rows(out / "sweep.csv")) == 4
    _check_summary(out, ["lpv", "lti"], 2)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    # Each was started in its own session: signal its group (the worker's nanny has a child).
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=120)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=120)


@pytest.fixture
def dask_scheduler(tmp_path):
    """``tcp://127.0.0.1:PORT`` of a scheduler with one single-threaded worker, both subprocesses."""
    distributed = pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = []
    try:
        for name, cmd in (
            (
                "scheduler",
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(port),
                    "--no-dashboard",
                ],
            ),
            (
                "worker",
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
            ),
        ):
            log = open(tmp_path / f"{name}.log", "w")  # noqa: SIM115 (closed with its process at the end)
            logs.append(log)
            procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
            if name == "scheduler":
                deadline = time.monotonic() + 600
                while True:  # the scheduler is up when its port accepts connections
                    assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
                    try:
                        socket.create_connection(("127.0.0.1", port), timeout=1).close()
                        break
                    except OSError:
                        assert time.monotonic() < deadline, "scheduler did not start"
                        time.sleep(0.2)
        with distributed.Client(address, timeout="600s") as client:
            client.wait_for_workers(1, timeout=600)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)
        for log in logs:
            log.close()


@pytest.mark.slow  # 14 s of CPU: a Dask scheduler and worker started as processes
def test_sweep_on_an_existing_scheduler(tmp_path, plan_file, dask_scheduler):
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--scheduler", dask_scheduler) == 0
    rows = sweep.read_rows(out / "sweep.csv")
    assert len(rows) == 4 and all(r["status"] != "crashed" for r in rows)
    _check_summary(out, ["lpv", "lti"], 2)


# ---------------------------------------------------------------------------
# Fault injection on the high-fidelity plant
# ---------------------------------------------------------------------------

FAULTS = CycleSettings(inject_solver_failure_rate=0.2, sensor_dropout_rate=0.1, seed=1)


@pytest.mark.parametrize(
    "controller", [pytest.param(c, marks=[pytest.mark.slow] if c == "nl" else []) for c in CONTROLLERS]
)  # NL-MPC: 20 s of CPU
def test_every_tracker_completes_the_cycle_under_faults(scenario, plan, controller):
    """20 % of the solves failed on purpose and 10 % of the measurements lost: each tracker
    holds its shifted previous solution / the last measurement and still finishes the cycle.

    The bound of 1 m on the mean error is loose on purpose (the fault-free figures are in
    docs/robustness.md): the test asserts the loop stays in control.
    """
    result, m = run_cycle(scenario, plan, controller=controller, plant="highfidelity", settings=FAULTS, quiet=True)
    print(
        f"{controller}: mean {m['mean_abs_tracking_error_m']:.3f} m, max {m['max_tracking_error_m']:.3f} m, "
        f"injected {m['injected_failures']}/{m['solve_time_s']['count']}, dropouts {m['sensor_dropouts']}, "
        f"real failures {m['solver_failures']}, collisions {m['collisions']}"
    )
    assert m["finite"] and not m["diverged"]
    assert m["injected_failures"] > 0 and m["sensor_dropouts"] > 0
    assert np.all(np.isfinite(result.u_cmd)) and np.all(np.isfinite(result.step_u))
    assert math.isfinite(m["mean_abs_tracking_error_m"]) and m["mean_abs_tracking_error_m"] < 1.0
    # The injected share is near its rate: 200 Bernoulli(0.2) steps have a std of ~2.8 %.
    assert 0.1 < m["injected_failures"] / m["solve_time_s"]["count"] < 0.3


@pytest.mark.slow  # 5 s: a sweep in a subprocess
def test_draw_ranges_from_the_command_line(tmp_path, plan_file):
    """`--lateral-range` / `--heading-range` set the draws' half-widths (recorded with the sweep),
    and the draws stay inside them; an absurd range is refused before any work."""
    out = tmp_path / "s"
    assert _sweep(out, plan_file, "--lateral-range", "1.5", "--heading-range", "0.2", n=3, controllers=("lpv",)) == 0
    config = json.loads((out / "sweep_config.json").read_text())
    assert config["ranges"]["lateral_offset_m"] == 1.5 and config["ranges"]["heading_offset_rad"] == 0.2
    rows = sweep.read_rows(out / "sweep.csv")
    assert all(abs(r["lateral_offset_m"]) <= 1.5 and abs(r["heading_offset_rad"]) <= 0.2 for r in rows)
    assert _sweep(tmp_path / "bad", plan_file, "--lateral-range", "20") == 2
    assert not (tmp_path / "bad").exists()


def test_the_summary_gives_where_the_stopped_machines_rest():
    """``stopped_min_end_clearance_m``: the smallest outline clearance where a stopped machine rests (the
    issue's "every stopped machine at least the stop margin away"), over stopped runs with a finite one."""

    def row(status, end):
        r = dict.fromkeys(sweep_rows.COLUMNS, None)
        r.update(controller="lpv", status=status, end_clearance_m=end, finite=True, error="")
        return r

    rows = [row("safe_stopped", 0.21), row("safe_stopped", 0.0), row("completed", -0.5), row("safe_stopped", math.inf)]
    assert sweep_rows.summarize(rows)["lpv"]["stopped_min_end_clearance_m"] == 0.0
    assert sweep_rows.summarize([row("completed", 0.4)])["lpv"]["stopped_min_end_clearance_m"] is None
