"""Numbers and files that passed the checks, then crashed or stalled (issue 28, items 3-6 and 11):
each is now refused where it is read, in one line naming it, or ends the run with exit 5."""

import argparse
import dataclasses
import json

import numpy as np
import pytest

import wl_drake.planning.shift_ahead as shift_ahead
from wl_drake.analysis.shift import run_shift
from wl_drake.cli import main
from wl_drake.cli.options import settings_from_args
from wl_drake.control import SpeedControllerParams
from wl_drake.errors import SimulationError, UserError
from wl_drake.optim import ipopt_options
from wl_drake.planning import CyclePlan, PlannerOptions, ShiftSettings, load_plan, plan_shift_cycle
from wl_drake.sim import CycleSettings, WallTimeGuard, build_loading_cycle, initial_state, simulate_cycle
from wl_drake.sim.shift import ShiftJob, ShiftState
from wl_drake.sim.snapshot import save_object
from wl_drake.site import ConfigError
from wl_drake.site.truck import TruckPose, site_truck_pose
from wl_drake.store import STATE_NAME

pytestmark = pytest.mark.loop  # closed loops of the kinematic plant, in-process


def run_main(argv, capsys) -> tuple[int, str]:
    """``wl-drake argv`` in this process: its exit code and its one error line (none: a traceback would
    have propagated out of ``main``)."""
    code = main([str(a) for a in argv])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("wl-drake: error:")]
    assert len(lines) == 1, lines
    return code, lines[0]


def _settings(data: dict, tmp_path) -> CycleSettings:
    """The settings file ``s.yaml`` holding ``data``, read as the commands read ``--settings``."""
    (tmp_path / "s.yaml").write_text(json.dumps(data))
    return settings_from_args(argparse.Namespace(settings=tmp_path / "s.yaml"))


# -- item 3: integers that reach a solver are within int32 -----------------------------------------


def _parser_error(argv, capsys) -> str:
    """The one error line of an argument the parser refuses (exit 2)."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if ": error: " in line]
    assert len(lines) == 1
    return lines[0]


def test_an_iteration_limit_beyond_int32_is_refused_by_the_parser(tmp_path, capsys):
    line = _parser_error(["plan", "--max-iterations", "3000000000", "--out", str(tmp_path / "p")], capsys)
    assert "--max-iterations: must be an integer in [1, 1000000], got 3000000000" in line
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--seed", "3000000000"],
        ["burden", "--horizons", "5", "2147483648"],
        ["operate", "--cycles", "1", "--max-iterations", "2147483648"],
    ],
    ids=["seed", "horizons", "shift-iterations"],
)
def test_every_integer_option_is_within_int32(argv, tmp_path, capsys):
    assert "must be <= 2147483647 (a 32-bit integer)" in _parser_error([*argv, "--out", str(tmp_path / "o")], capsys)


@pytest.mark.parametrize(
    "starts, message",
    [(["hot"], "invalid choice: 'hot'"), (["cold", "cold"], "--plan-starts: free_starts: must be distinct")],
)
def test_a_shifts_starts_are_named(starts, message, tmp_path, capsys):
    argv = ["operate", "--cycles", "1", "--plan-starts", *starts, "--out", str(tmp_path / "o")]
    if starts == ["hot"]:
        assert message in _parser_error(argv, capsys)
    else:
        code, line = run_main(argv, capsys)
        assert code == 2 and message in line
    assert not (tmp_path / "o").exists()


def test_starts_with_the_fixed_planner_are_refused(tmp_path, capsys):
    argv = ["operate", "--cycles", "1", "--timing", "fixed", "--plan-starts", "cold", "--out", str(tmp_path / "o")]
    code, line = run_main(argv, capsys)
    assert code == 2 and "--plan-starts: the starts are the free-time planner's" in line
    assert not (tmp_path / "o").exists()


def test_planner_options_and_solver_options_name_an_integer_beyond_int32(default_scenario):
    with pytest.raises(ValueError, match=r"^max_iterations: must be <= 1000000"):
        PlannerOptions(max_iterations=3_000_000_000).validate_for(default_scenario)
    with pytest.raises(ValueError, match=r"^max_iter: an option of Ipopt must be a 32-bit integer"):
        ipopt_options(max_iter=2**31)


# -- item 4: physically meaningless settings are refused at load -----------------------------------


@pytest.mark.parametrize("gain", [1e6, 1e30])
def test_a_speed_gain_no_speed_loop_can_run_is_refused_at_load(gain, tmp_path):
    with pytest.raises(ConfigError, match=r"s\.yaml: speed_controller\.kp: must be <= 200 1/s, .* unstable"):
        _settings({"speed_controller": {"kp": gain}}, tmp_path)
    with pytest.raises(ConfigError, match=r"speed_controller\.ki: must be <= 40000"):
        _settings({"speed_controller": {"ki": 1e6}}, tmp_path)
    SpeedControllerParams(kp=200.0, ki=4e4).validate()  # the bounds themselves are allowed


def test_a_tipping_payload_is_a_one_line_error_naming_the_field(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text("highfidelity: {mass: {payload_mass: 50000}}\n")
    code, line = run_main(["run", "--settings", tmp_path / "s.yaml", "--out", tmp_path / "r"], capsys)
    assert code == 2 and "s.yaml: highfidelity.mass.payload_mass:" in line and "would tip forward" in line
    assert not (tmp_path / "r").exists()


def test_a_tipping_payload_is_refused_when_the_loop_is_built_too(default_scenario, default_plan):
    for group, path in (
        ("highfidelity", "highfidelity.mass.payload_mass"),
        ("multibody", "multibody.bodies.payload_mass"),
    ):
        settings = CycleSettings()
        target = settings.highfidelity.mass if group == "highfidelity" else settings.multibody.bodies
        target.payload_mass = 50_000.0
        with pytest.raises(ConfigError, match=rf"^settings: {path.replace('.', r'[.]')}: .*would tip forward"):
            build_loading_cycle(default_scenario, default_plan, settings=settings)


def test_a_number_far_beyond_any_setting_is_refused_at_load(tmp_path):
    with pytest.raises(ConfigError, match=r"s\.yaml: highfidelity\.mass\.rear_body_mass: must be within \+-1e\+12"):
        _settings({"highfidelity": {"mass": {"rear_body_mass": 1e300}}}, tmp_path)
    with pytest.raises(ConfigError, match=r"highfidelity\.ground\.slope_modes: must be <= 1000"):
        _settings({"highfidelity": {"ground": {"slope_modes": 10**9}}}, tmp_path)
    with pytest.raises(ConfigError, match=r"highfidelity\.noise\.horizon: .* samples"):
        _settings({"highfidelity": {"noise": {"horizon": 1e9}}}, tmp_path)


# -- item 4: the wall-time guard -------------------------------------------------------------------


def test_the_wall_time_guard_ends_a_run_over_its_budget_with_a_simulation_error(default_scenario, default_plan):
    settings = CycleSettings(wall_time_guard=WallTimeGuard(factor=0.0, floor_s=0.0))  # no time at all
    diagram, systems = build_loading_cycle(default_scenario, default_plan, settings=settings)
    with pytest.raises(SimulationError, match=r"fell behind the wall clock: .* wall_time_guard"):
        simulate_cycle(diagram, systems, default_scenario, default_plan, settings, t_final=2.0)
    assert SimulationError.exit_code == 5


def test_the_wall_time_guard_does_not_change_a_run(default_scenario, default_plan):
    runs = []
    for guard in (WallTimeGuard(), WallTimeGuard(enabled=False)):
        settings = CycleSettings(wall_time_guard=guard)
        diagram, systems = build_loading_cycle(default_scenario, default_plan, settings=settings)
        runs.append(simulate_cycle(diagram, systems, default_scenario, default_plan, settings, t_final=4.0))
    assert np.array_equal(runs[0].t, runs[1].t) and np.array_equal(runs[0].x, runs[1].x)
    assert np.array_equal(runs[0].u_cmd, runs[1].u_cmd)


def test_the_wall_time_guard_ends_a_shift_cycle(default_scenario, default_plan, tmp_path, monkeypatch):
    # The cycle's plan is the offline plan (planning it would cost a minute): the guard is the runner's.
    monkeypatch.setattr(
        shift_ahead, "plan_shift_cycle", lambda scenario, *a, **k: CyclePlan(default_plan, scenario, knots=(100, 100))
    )
    settings = CycleSettings(wall_time_guard=WallTimeGuard(factor=0.0, floor_s=0.0))
    settings.replan.extra_knots = [25, 50]
    job = ShiftJob(default_scenario, [site_truck_pose(default_scenario)], "lpv", "kinematic", settings)
    with pytest.raises(SimulationError, match="fell behind the wall clock"):
        run_shift(job, tmp_path / "shift")


# -- item 5: the shift state read back -------------------------------------------------------------


@pytest.mark.parametrize("content", [b"\x80\x05garbage", b""], ids=["garbage", "truncated"])
def test_a_corrupt_shift_state_is_a_one_line_error_naming_it(content, tmp_path, capsys):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / STATE_NAME).write_bytes(content)
    code, line = run_main(
        [
            "operate",
            "--cycles",
            "1",
            "--plant",
            "kinematic",
            "--truck-region",
            "2",
            "5",
            "11",
            "14",
            "--resume",
            "--out",
            tmp_path / "o",
        ],
        capsys,
    )
    assert code == 2 and f"{tmp_path / 'o' / STATE_NAME}: not a shift state" in line and "truncated or corrupt" in line


def test_a_shift_state_of_another_kind_is_refused(default_scenario, tmp_path):
    save_object({"next_cycle": 1}, tmp_path / STATE_NAME)
    job = ShiftJob(default_scenario, [TruckPose(3.7, 11.5, 1.57)], "lpv", "kinematic")
    with pytest.raises(UserError, match="not a shift state written by wl-drake operate"):
        run_shift(job, tmp_path, resume=True)


# -- item 11: the resume mismatch names the setting --------------------------------------------------


def test_a_resume_with_another_setting_names_it(default_scenario, tmp_path):
    trucks = [TruckPose(3.7, 11.5, 1.57)] * 2
    saved = ShiftJob(default_scenario, trucks, "lpv", "kinematic", CycleSettings(), ShiftSettings(), PlannerOptions())
    save_object(ShiftState(saved.fingerprint(1), 1, None, None, None, None, saved.identity(1)), tmp_path / STATE_NAME)
    other = dataclasses.replace(saved, settings=CycleSettings())
    other.settings.mpc.horizon = 15
    with pytest.raises(
        UserError,
        match=r"--resume: settings mpc\.horizon differs .*\(settings\.mpc\.horizon: 10 "
        r"there, 15 now\)",
    ):
        run_shift(other, tmp_path, resume=True)
    with pytest.raises(UserError, match=r"--resume: --controller differs .*\"lpv\" there, \"nl\" now"):
        run_shift(dataclasses.replace(saved, controller="nl"), tmp_path, resume=True)


# -- item 6 and 11: files read back go through the strict loader ------------------------------------


def test_a_truck_pose_beyond_the_site_cap_is_refused_at_load_and_leaves_no_folder(tmp_path, capsys):
    (tmp_path / "poses.yaml").write_text("poses: [{x: 1e300, y: 18, yaw: 3.2}]\n")
    code, line = run_main(
        [
            "operate",
            "--cycles",
            "1",
            "--plant",
            "kinematic",
            "--truck-poses",
            tmp_path / "poses.yaml",
            "--out",
            tmp_path / "o",
        ],
        capsys,
    )
    assert code == 2 and "poses.yaml: poses[0].x: must be within +-1e+06" in line
    assert not (tmp_path / "o").exists()


def test_a_truck_pose_out_of_reach_is_skipped_without_planning(default_scenario):
    x0 = initial_state(default_scenario, CycleSettings())
    cp = plan_shift_cycle(
        default_scenario, TruckPose(1e6, 18.0, 3.2), x0, 0.0, cfg=PlannerOptions(), settings=ShiftSettings()
    )
    assert cp.plan is None and cp.confirmed_unreachable and cp.attempts == 0
    assert "pile_to_truck spans 1e+06 m, beyond the" in cp.reason


def _edit_plan(path, edit):
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d.pop("scenario"), "not a plan file (scenario: missing required field)"),
        (lambda d: d["halves"][0].pop("x"), "not a plan file (halves[0].x: missing required field)"),
        (lambda d: d["halves"][0]["t"].__setitem__(3, 1e300), "halves[0].t[3]: must be within +-1e+06"),
        (lambda d: d.__setitem__("N", "100"), "N: expected an integer, got string '100'"),
        (lambda d: d["halves"][1].__setitem__("colour", "red"), "halves[1].colour: unknown field"),
    ],
    ids=["no-scenario", "no-x", "huge-time", "string-N", "unknown-field"],
)
def test_a_damaged_plan_file_names_what_is_missing_or_wrong(edit, words, default_plan, tmp_path):
    path = _edit_plan(default_plan.save(tmp_path / "plan.json"), edit)
    with pytest.raises(UserError) as e:
        load_plan(path)
    assert words in str(e.value) and "KeyError" not in str(e.value)
