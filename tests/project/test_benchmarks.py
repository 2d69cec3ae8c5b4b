"""The benchmark scripts run and print well-formed figures on tiny cases (no timing asserted)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
NUMBER = r"[0-9]+(?:\.[0-9]+)?"


def _run(args, timeout=1800):
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    return r.stdout


@pytest.mark.slow  # 8 s of CPU (--cpu-durations, 2026-12-23)
def test_bench_planner_prints_time_iterations_cost_per_half():
    out = _run([str(SCRIPTS / "bench_planner.py"), "--repeats", "1"])
    for half in ("pile_to_truck", "truck_to_pile"):
        line = next(l for l in out.splitlines() if l.startswith(half))
        assert re.search(rf"{half}\s+{NUMBER}\s+{NUMBER}\s+\d+\s+{NUMBER}", line), line


@pytest.mark.slow  # 4 s
def test_bench_cycle_prints_real_time_factors():
    out = _run([str(SCRIPTS / "bench_cycle.py"), "--controllers", "lpv", "--plants", "kinematic", "--repeats", "1"])
    m = re.search(rf"lpv\s+kinematic\s+({NUMBER})\s+({NUMBER})x", out)
    assert m, out
    assert float(m.group(2)) > 0


@pytest.mark.slow  # 4 s
def test_bench_qp_prints_both_paths_and_the_ratio():
    out = _run([str(SCRIPTS / "bench_qp.py"), "--repeats", "1", "--horizon", "5"])
    assert re.search(rf"\(a\) tracker update.*median\s+{NUMBER} ms", out), out
    assert re.search(rf"\(b\) osqp package.*median\s+{NUMBER} ms", out), out
    assert re.search(rf"ratio \(a\)/\(b\) of medians: {NUMBER}", out), out


@pytest.mark.slow  # 8 s of CPU
def test_profile_step_prints_every_stage():
    out = _run([str(SCRIPTS / "profile_step.py"), "--horizon", "5"])
    for stage in ("jacobians", "condense", "program updates", "Drake Solve", "whole core step"):
        assert stage in out


@pytest.mark.slow  # 7 s
def test_burden_command_writes_well_formed_json_and_figure(tmp_path):
    _run(
        [
            "-m",
            "wl_drake",
            "burden",
            "--horizons",
            "3",
            "6",
            "--controllers",
            "lpv",
            "lti",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    doc = json.loads((tmp_path / "burden.json").read_text())
    assert doc["horizons"] == [3, 6]
    for c in ("lpv", "lti"):
        for h in ("3", "6"):
            e = doc["controllers"][c][h]
            assert 0 < e["p5_s"] <= e["median_s"] <= e["p95_s"] <= e["max_s"]
            assert len(e["repeat_medians_s"]) == doc["repeats"] and min(e["repeat_medians_s"]) > 0
            assert e["mean_abs_tracking_error_m"] >= 0
    assert (tmp_path / "burden.png").stat().st_size > 10_000


@pytest.mark.slow  # 6 s
def test_bench_tracker_period_prints_both_settings_and_the_ratio():
    out = _run([str(SCRIPTS / "bench_tracker_period.py"), "--horizon", "5"])
    for label in ("(a) paper setting, tracker update", "(b) default, estimator update", "(b) default, whole work"):
        assert re.search(rf"{re.escape(label)}\s+median {NUMBER} ms", out), out
    assert re.search(rf"ratio \(b\) whole / \(a\) of medians: {NUMBER}", out), out
