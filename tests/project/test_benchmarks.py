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


@pytest.mark.slow  # one free-time cycle planned
def test_reachability_plans_the_free_time_rows_against_saved_search_rows(tmp_path):
    search = tmp_path / "search.jsonl"
    row = {"dx": 0.0, "dy": 0.0, "yaw": 0.0, "timing": "fixed", "planned": False, "knots": [0, 0], "reason": "x"}
    search.write_text(json.dumps({**row, "wall_s": 1.0}) + "\n")
    out = _run(
        [str(SCRIPTS / "reachability.py"), "--dx", "0", "--dy", "0", "--yaw", "0", "--workers", "1"]
        + ["--search-rows", str(search), "--shift-chain"]
    )
    assert "1 placements x 1 planners" in out
    assert re.search(r"free\s+plans \(N \d+\+\d+\), try 1", out), out  # operate's chain: the first try plans it
    # The site's own truck plans by the free-time planner; the saved search row says it did not.
    assert re.search(r"planned: free-time 1, search 0 of 1; newly planned by the free-time planner 1", out), out
    missing = subprocess.run(
        [sys.executable, str(SCRIPTS / "reachability.py"), "--dx", "1", "--dy", "0", "--yaw", "0"]
        + ["--search-rows", str(search)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert missing.returncode == 2 and "no search row" in missing.stderr and "Traceback" not in missing.stderr
