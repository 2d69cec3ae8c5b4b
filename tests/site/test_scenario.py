"""Scenario file format: the shipped sites load, equal content hashes equal, and every
kind of bad input raises a one-line :class:`ScenarioError` naming the full field path,
also through the CLI (exit code 2, one stderr line, no traceback)."""

import copy
import dataclasses
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

from wl_drake.errors import UserError
from wl_drake.model import Rectangle, VehicleParams, axle_points, signed_distance, wrap_angle
from wl_drake.site.scenario import (
    Obstacle,
    PlannerConfig,
    Scenario,
    ScenarioError,
    default_scenario_path,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    shipped_scenarios,
)

pytestmark = pytest.mark.unit

REPO = pathlib.Path(__file__).resolve().parents[2]

# The paper's site exactly as the format's specification gives it (shipped as 'paper').
SPEC_PAPER = {
    "name": "paper",
    "vehicle": {"L_f": 1.6, "L_r": 1.6, "v_max": 2.5, "gdot_max": 0.25, "gamma_max": 0.4},
    "loading_pose": [0.0, 0.0, 0.0, 0.0],
    "unloading_pose": [3.7, 6.5, 1.5707963267948966, 0.0],
    "obstacles": [
        # The paper's site; the bucket (never the frames) may reach into the pile and over the truck.
        {"name": "pile", "center": [6.3, 0.0], "size": [4.0, 8.0], "yaw": 0.0, "bucket_may_enter": True},
        {
            "name": "truck",
            "center": [3.7, 12.2],
            "size": [9.0, 2.6],
            "yaw": 3.141592653589793,
            "bucket_may_enter": True,
        },
    ],
    "safety_distance": 1.0,
    "planner": {"N": 100, "Ts": 0.2},
}

# The default site: the paper's with the unloading pose and the truck 1 m towards -x, where the rear
# frame passes the pile's corner by the outline's safety distance (issue 25, docs/planner.md).
SPEC_DEFAULT = copy.deepcopy(SPEC_PAPER)
SPEC_DEFAULT["name"] = "default"
SPEC_DEFAULT["unloading_pose"][0] = 2.7
SPEC_DEFAULT["obstacles"][1]["center"][0] = 2.7


@pytest.fixture
def good() -> dict:
    return copy.deepcopy(SPEC_DEFAULT)


def _write(tmp_path: pathlib.Path, data, suffix: str = ".json") -> pathlib.Path:
    path = tmp_path / f"site{suffix}"
    if isinstance(data, str):
        path.write_text(data)
    elif suffix == ".json":
        path.write_text(json.dumps(data, indent=1))
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ---------------------------------------------------------------------------
# Shipped scenarios
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name, spec", [("default", SPEC_DEFAULT), ("paper", SPEC_PAPER)])
def test_shipped_default_and_paper_are_the_specified_sites(name, spec):
    shipped = json.loads(shipped_scenarios()[name].read_text())
    # The cycle model's section (issue 29) spelled out with its defaults, and where a shift draws the truck.
    assert shipped.pop("work_cycle") == {"material": "mixed_aggregate", "truck_side_height": 2.5}
    shipped.pop("truck_placement", None)
    assert shipped == spec


def test_shipped_default_loads_as_the_default():
    s = load_scenario()
    assert s == load_scenario(default_scenario_path())
    assert s.name == "default"
    assert s.vehicle == VehicleParams()  # the spec's vehicle is the paper's, defaults elsewhere
    assert s.planner == PlannerConfig(N=100, Ts=0.2)
    assert [o.name for o in s.obstacles] == ["pile", "truck"]
    assert s.rectangles()[1] == Rectangle(
        center=(2.7, 12.2), size=(9.0, 2.6), yaw=math.pi, name="truck", bucket_may_enter=True
    )


def test_shipped_scenarios_lists_both_layouts():
    shipped = shipped_scenarios()
    assert set(shipped) == {"default", "paper", "quarry"}
    assert shipped["default"] == default_scenario_path()
    assert shipped["quarry"].suffix == ".yaml"
    assert resolve_scenario("quarry") == shipped["quarry"]
    assert resolve_scenario(None) == default_scenario_path()


@pytest.mark.parametrize("name", ["default", "paper", "quarry"])
def test_shipped_scenario_loads_and_validates(name):
    s = load_scenario(shipped_scenarios()[name])
    assert isinstance(s, Scenario) and s.name == name
    assert all(isinstance(o, Obstacle) for o in s.obstacles)
    assert isinstance(s.vehicle, VehicleParams)
    assert isinstance(s.planner.N, int) and isinstance(s.planner.Ts, float)
    assert len(s.sha256()) == 64
    # The file's content round-trips through to_dict and the same validation.
    again = scenario_from_dict(s.to_dict())
    assert again == s and again.sha256() == s.sha256()


def _in_frame(pose, point) -> np.ndarray:
    """``point`` in the frame of rear-axle ``pose`` (x ahead, y to the left)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = np.asarray(point) - np.asarray(pose[:2])
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def test_quarry_is_a_different_y_shaped_site():
    """The layout the second site promises: the truck on the right and rotated, a
    ~90 deg heading change, the front axle 1.2 m from the truck side (the bucket over it), the rock away
    from both poses; and different from the default."""
    q = load_scenario(shipped_scenarios()["quarry"])
    d = load_scenario()
    assert q.sha256() != d.sha256()
    obstacles = {o.name: o for o in q.obstacles}
    assert set(obstacles) == {"pile", "truck", "rock"}
    truck = obstacles["truck"]
    # Truck on the -y side of the loading pose's frame; truck not axis-aligned.
    assert _in_frame(q.loading_pose, truck.center)[1] < -5.0
    assert abs(math.sin(truck.yaw)) > 0.1
    # Heading change about -90 deg (the default turns +90 deg).
    turn = float(wrap_angle(q.unloading_pose[2] - q.loading_pose[2]))
    assert turn == pytest.approx(-math.pi / 2, abs=math.radians(10))
    # The unloading pose faces the truck side square on, front axle 1.2 m from it, as in the default site.
    p = q.vehicle
    _, _, front = axle_points(np.asarray(q.unloading_pose), p)
    gap = float(signed_distance(front, truck.rectangle()))
    assert 1.15 <= gap <= 1.25
    assert abs(math.cos(q.unloading_pose[2] - (truck.yaw - math.pi / 2))) == pytest.approx(1.0, abs=1e-6)
    # The rock is small and far from both poses (it is not meant to block the Y path).
    rock = obstacles["rock"]
    assert rock.size[0] * rock.size[1] < 4.0
    for pose in (q.loading_pose, q.unloading_pose):
        for point in axle_points(np.asarray(pose), p):
            assert float(signed_distance(point, rock.rectangle())) > 5.0


# ---------------------------------------------------------------------------
# Hashing and building
# ---------------------------------------------------------------------------

EQUIVALENT_YAML = """\
# The default site in YAML: other key order, ints for floats, defaults spelled out.
planner: {Ts: 0.2, N: 100}
safety_distance: 1
name: default
obstacles:
  - {size: [4, 8], center: [6.3, 0], name: pile, bucket_may_enter: true}
  - name: truck
    center: [2.7, 12.2]
    size: [9, 2.6]
    yaw: 3.141592653589793
    bucket_may_enter: yes
loading_pose: [0, 0, 0, -0.0]
unloading_pose: [2.7, 6.5, 1.5707963267948966, 0]
vehicle:
  gamma_max: 0.4
  gdot_max: 0.25
  v_max: 2.5
  L_r: 1.6
  L_f: 1.6
""" + "".join(  # VehicleParams' own defaults, spelled out
    f"  {k}: {getattr(VehicleParams(), k)!r}\n"
    for k in ("a_max", "gddot_max", "width", "rear_overhang", "front_overhang", "bucket_reach", "bucket_width")
)


def test_json_and_equivalent_yaml_hash_the_same(tmp_path):
    from_json = load_scenario(default_scenario_path())
    from_yaml = load_scenario(_write(tmp_path, EQUIVALENT_YAML, ".yaml"))
    assert from_yaml == dataclasses.replace(from_json, truck_placement=from_yaml.truck_placement)
    assert from_yaml.sha256() == from_json.sha256()


def test_hash_changes_with_content(good):
    base = scenario_from_dict(good).sha256()
    for change in (
        lambda d: d.update(name="other"),
        lambda d: d["obstacles"][0].update(yaw=1e-9),
        lambda d: d["vehicle"].update(a_max=1.5),
        lambda d: d["planner"].update(N=101),
    ):
        changed = copy.deepcopy(good)
        change(changed)
        assert scenario_from_dict(changed).sha256() != base


def test_hash_ignores_int_float_spelling_of_programmatic_values():
    a = scenario_from_dict(SPEC_DEFAULT)
    b = dataclasses.replace(a, safety_distance=1, loading_pose=[0, 0, 0, 0])
    assert b.sha256() == a.sha256()


def test_optional_fields_are_used_not_defaulted(good):
    # front_overhang 0.5: the front frame 0.6 m from the pile at the loading pose (the outline keeps 0.55)
    good["vehicle"].update(a_max=2.0, gddot_max=0.7, width=3.0, rear_overhang=0.0, front_overhang=0.5, bucket_reach=3.5)
    good["obstacles"][0].pop("yaw")
    good["outline_safety_distance"] = 0.55
    s = scenario_from_dict(good)
    assert (s.vehicle.a_max, s.vehicle.gddot_max, s.vehicle.width) == (2.0, 0.7, 3.0)
    assert (s.vehicle.rear_overhang, s.vehicle.front_overhang, s.vehicle.bucket_reach) == (0.0, 0.5, 3.5)
    assert s.obstacles[0].yaw == 0.0 and s.outline_safety_distance == 0.55


def test_edge_values_are_valid(good):
    good["obstacles"] = []
    good["loading_pose"][3] = 0.4  # |gamma| == gamma_max is allowed
    good["planner"] = {"N": 1, "Ts": 1.0e-3}
    s = scenario_from_dict(good)
    assert s.obstacles == [] and s.rectangles() == []


def test_json_exponent_numbers_are_numbers(tmp_path, good):
    # PyYAML (YAML 1.1) would read 2e-1 and 1E0 as strings; they are valid JSON numbers.
    text = (
        json.dumps(good).replace('"Ts": 0.2', '"Ts": 2e-1').replace('"safety_distance": 1.0', '"safety_distance": 1E0')
    )
    s = load_scenario(_write(tmp_path, text))
    assert s.planner.Ts == 0.2 and s.safety_distance == 1.0


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(VehicleParams)])
def test_every_vehicle_param_has_a_validation_rule(name):
    """VehicleParams.validate() checks every field: a negative value is refused, naming it."""
    with pytest.raises(ValueError, match=rf"^{name}: must (be|exceed)"):
        dataclasses.replace(VehicleParams(), **{name: -1.0}).validate()


def test_scenario_error_is_a_one_line_user_error():
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"name": "x"})
    assert isinstance(info.value, UserError) and isinstance(info.value, ValueError)
    assert info.value.exit_code == 2
    assert str(info.value).startswith("<dict>: ")
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------------------
# Invalid documents (as data, written to JSON and to YAML)
# ---------------------------------------------------------------------------


def _set(path: str, value):
    """Mutation setting a dotted/indexed path, e.g. ``obstacles[1].size[0]``."""

    def apply(d):
        parts = path.replace("]", "").replace("[", ".").split(".")
        for part in parts[:-1]:
            d = d[int(part)] if isinstance(d, list) else d[part]
        last = parts[-1]
        d[int(last) if isinstance(d, list) else last] = value

    return apply


def _delete(path: str):
    def apply(d):
        parts = path.replace("]", "").replace("[", ".").split(".")
        for part in parts[:-1]:
            d = d[int(part)] if isinstance(d, list) else d[part]
        del d[parts[-1]]

    return apply


# (id, mutation, expected field path, expected words in the problem)
BAD_DATA = [
    # missing required fields
    *[
        (f"missing-{p}", _delete(p), p, "missing required field")
        for p in (
            "name",
            "vehicle",
            "loading_pose",
            "unloading_pose",
            "obstacles",
            "safety_distance",
            "planner",
            "vehicle.L_f",
            "vehicle.L_r",
            "vehicle.v_max",
            "vehicle.gdot_max",
            "vehicle.gamma_max",
            "planner.N",
            "planner.Ts",
        )
    ],
    ("missing-obstacle-name", lambda d: d["obstacles"][1].pop("name"), "obstacles[1].name", "missing"),
    ("missing-obstacle-center", lambda d: d["obstacles"][0].pop("center"), "obstacles[0].center", "missing"),
    ("missing-obstacle-size", lambda d: d["obstacles"][1].pop("size"), "obstacles[1].size", "missing"),
    # unknown fields
    ("unknown-top", _set("seed", 3), "seed", "unknown field"),
    ("unknown-vehicle-typo", lambda d: d["vehicle"].update(l_f=1.6), "vehicle.l_f", "did you mean 'L_f'"),
    ("unknown-obstacle", _set("obstacles[1].colour", "red"), "obstacles[1].colour", "unknown field"),
    ("unknown-planner", _set("planner.solver", "ipopt"), "planner.solver", "unknown field"),
    # wrong types
    ("bool-number", _set("vehicle.L_f", True), "vehicle.L_f", "expected a number, got boolean true"),
    ("string-number", _set("vehicle.v_max", "2.5"), "vehicle.v_max", "expected a number, got string '2.5'"),
    ("string-nan", _set("safety_distance", "nan"), "safety_distance", "expected a number, got string 'nan'"),
    ("null-number", _set("obstacles[1].size[0]", None), "obstacles[1].size[0]", "expected a number, got null"),
    ("list-number", _set("planner.Ts", [0.2]), "planner.Ts", "expected a number"),
    ("float-N", _set("planner.N", 100.0), "planner.N", "expected an integer, got float 100.0"),
    ("string-N", _set("planner.N", "100"), "planner.N", "expected an integer, got string"),
    ("bool-N", _set("planner.N", True), "planner.N", "expected an integer, got boolean"),
    ("int-name", _set("name", 5), "name", "expected a string"),
    ("empty-name", _set("name", "  "), "name", "must not be empty"),
    ("vehicle-list", _set("vehicle", [1.6, 1.6]), "vehicle", "expected a mapping"),
    ("planner-null", _set("planner", None), "planner", "expected a mapping, got null"),
    ("obstacles-mapping", _set("obstacles", {"pile": {}}), "obstacles", "expected a list of obstacles"),
    ("obstacle-string", _set("obstacles[0]", "pile"), "obstacles[0]", "expected a mapping"),
    ("pose-string", _set("loading_pose", "0 0 0 0"), "loading_pose", "expected a list of 4 numbers"),
    ("pose-entry-bool", _set("unloading_pose[2]", False), "unloading_pose[2]", "expected a number"),
    ("obstacle-name-int", _set("obstacles[0].name", 1), "obstacles[0].name", "expected a string"),
    ("yaw-string", _set("obstacles[1].yaw", "pi"), "obstacles[1].yaw", "expected a number"),
    # ranges
    ("N-zero", _set("planner.N", 0), "planner.N", "must be > 0"),
    ("N-negative", _set("planner.N", -5), "planner.N", "must be > 0"),
    ("Ts-zero", _set("planner.Ts", 0.0), "planner.Ts", "must be > 0"),
    ("Ts-negative", _set("planner.Ts", -0.2), "planner.Ts", "must be > 0"),
    *[
        (f"nonpositive-{k}", _set(f"vehicle.{k}", v), f"vehicle.{k}", "must be > 0")
        for k, v in (
            ("L_f", 0.0),
            ("L_r", -1.6),
            ("v_max", 0),
            ("gdot_max", -0.25),
            ("gamma_max", 0.0),
            ("a_max", 0.0),
            ("gddot_max", -0.5),
            ("width", 0.0),
        )
    ],
    ("negative-rear-overhang", _set("vehicle.rear_overhang", -0.1), "vehicle.rear_overhang", "must be >= 0"),
    ("negative-front-overhang", _set("vehicle.front_overhang", -2.2), "vehicle.front_overhang", "must be >= 0"),
    ("gamma-max-right-angle", _set("vehicle.gamma_max", 1.6), "vehicle.gamma_max", "must be < 1.5708"),
    ("safety-zero", _set("safety_distance", 0.0), "safety_distance", "must be > 0"),
    # finite but absurd: these overflowed in numpy downstream
    ("pose-huge", _set("unloading_pose[0]", 1e300), "unloading_pose[0]", "must be within +-1e+06"),
    ("center-huge", _set("obstacles[0].center[1]", -2e6), "obstacles[0].center[1]", "must be within +-1e+06"),
    ("gamma-max-subnormal", _set("vehicle.gamma_max", 5e-324), "vehicle.gamma_max", "must be >= 1e-06"),
    ("Ts-tiny", _set("planner.Ts", 1e-9), "planner.Ts", "must be >= 1e-06"),
    ("N-huge", _set("planner.N", 2**63), "planner.N", "must be <= 100000"),
    ("size-zero", _set("obstacles[1].size[0]", 0.0), "obstacles[1].size[0]", "must be > 0"),
    ("size-negative", _set("obstacles[0].size[1]", -8.0), "obstacles[0].size[1]", "must be > 0"),
    # list lengths
    ("pose-3", _set("loading_pose", [0.0, 0.0, 0.0]), "loading_pose", "expected 4 numbers, got 3"),
    ("pose-5", _set("unloading_pose", [3.7, 6.5, 1.57, 0.0, 0.0]), "unloading_pose", "expected 4 numbers, got 5"),
    ("center-1", _set("obstacles[1].center", [3.7]), "obstacles[1].center", "expected 2 numbers, got 1"),
    ("size-3", _set("obstacles[0].size", [4.0, 8.0, 1.0]), "obstacles[0].size", "expected 2 numbers, got 3"),
    # cross-field checks
    (
        "duplicate-obstacle-name",
        _set("obstacles[1].name", "pile"),
        "obstacles[1].name",
        "duplicate obstacle name 'pile' (also obstacles[0])",
    ),
    ("pose-gamma", _set("loading_pose[3]", 0.5), "loading_pose[3]", "exceeds vehicle.gamma_max"),
    ("pose-gamma-negative", _set("unloading_pose[3]", -0.41), "unloading_pose[3]", "exceeds vehicle.gamma_max"),
    (
        "pose-front-axle-near-pile",
        _set("loading_pose[0]", 1.0),
        "loading_pose",
        "front axle at (4.200, 0.000) is 0.100 m from obstacle 'pile'",
    ),
    (
        "pose-front-axle-near-truck",
        _set("unloading_pose[1]", 7.5),
        "unloading_pose",
        "front axle at (2.700, 10.700) is 0.200 m from obstacle 'truck'",
    ),
    (
        "pose-rear-axle-inside",
        _set("loading_pose", [6.3, 0.0, 0.0, 0.0]),
        "loading_pose",
        "rear axle at (6.300, 0.000) is inside obstacle 'pile' (signed distance -2.000 m",
    ),
    (
        "pose-joint-near-post",
        lambda d: d["obstacles"].append({"name": "post", "center": [4.0, 8.1], "size": [1.0, 1.0]}),
        "unloading_pose",
        "joint at (2.700, 8.100) is 0.800 m from obstacle 'post' (signed distance 0.800 m < safety_distance 1.000 m)",
    ),
]


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
@pytest.mark.parametrize("case_id, mutate, field_path, problem", BAD_DATA, ids=[c[0] for c in BAD_DATA])
def test_invalid_document_names_the_field(tmp_path, good, suffix, case_id, mutate, field_path, problem):
    mutate(good)
    path = _write(tmp_path, good, suffix)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field_path}: "), message
    assert problem in message
    assert "\n" not in message
    assert info.value.path == field_path


def test_scenario_from_dict_uses_the_same_checks(good):
    good["vehicle"]["L_f"] = float("nan")
    with pytest.raises(ScenarioError, match=r"^site\.yaml: vehicle\.L_f: expected a finite number, got nan$"):
        scenario_from_dict(good, source="site.yaml")


# ---------------------------------------------------------------------------
# Invalid files (text-level problems)
# ---------------------------------------------------------------------------

GOOD_YAML = yaml.safe_dump(SPEC_DEFAULT, sort_keys=False)


def _yaml_with(old: str, new: str) -> str:
    assert old in GOOD_YAML, old
    return GOOD_YAML.replace(old, new, 1)


# (id, file text, expected field path or "" for file-level, expected words)
BAD_TEXT = [
    ("yaml-nan", _yaml_with("v_max: 2.5", "v_max: .nan"), "vehicle.v_max", "expected a finite number, got nan"),
    ("yaml-inf", _yaml_with("Ts: 0.2", "Ts: .inf"), "planner.Ts", "expected a finite number, got inf"),
    (
        "yaml-neg-inf",
        _yaml_with("safety_distance: 1.0", "safety_distance: -.inf"),
        "safety_distance",
        "expected a finite number",
    ),
    (
        "json-NaN",
        json.dumps(SPEC_DEFAULT).replace('"gdot_max": 0.25', '"gdot_max": NaN'),
        "vehicle.gdot_max",
        "expected a finite number, got nan",
    ),
    (
        "json-Infinity",
        json.dumps(SPEC_DEFAULT).replace('"gdot_max": 0.25', '"gdot_max": -Infinity'),
        "vehicle.gdot_max",
        "expected a finite number, got -inf",
    ),
    ("quoted-NaN", _yaml_with("L_r: 1.6", "L_r: 'NaN'"), "vehicle.L_r", "expected a number, got string 'NaN'"),
    ("quoted-number", _yaml_with("L_r: 1.6", "L_r: '1.6'"), "vehicle.L_r", "expected a number, got string"),
    ("yaml-bool", _yaml_with("gamma_max: 0.4", "gamma_max: yes"), "vehicle.gamma_max", "got boolean true"),
    ("duplicate-top-key", "name: other\n" + GOOD_YAML, "name", "duplicate key (line 1 and line 2)"),
    ("duplicate-vehicle-key", _yaml_with("  L_r: 1.6\n", "  L_r: 1.6\n  L_f: 2.0\n"), "vehicle.L_f", "duplicate key"),
    (
        "duplicate-json-key",
        json.dumps(SPEC_DEFAULT).replace('"N": 100', '"N": 100, "N": 50'),
        "planner.N",
        "duplicate key",
    ),
    (
        "duplicate-obstacle-key",
        json.dumps(SPEC_DEFAULT).replace('"yaw": 0.0', '"yaw": 0.0, "yaw": 1.0'),
        "obstacles[0].yaw",
        "duplicate key",
    ),
    ("top-level-list", "- name: default\n", "top level", "expected a mapping, got a list of 1"),
    ("top-level-scalar", "just words\n", "top level", "expected a mapping, got string 'just words'"),
    ("empty-file", "", "", "empty file"),
    ("comments-only", "# nothing here\n", "", "empty file"),
    ("broken-yaml", "name: default\nvehicle: {L_f: 1.6\n", "", "not valid YAML or JSON"),
    ("broken-json", json.dumps(SPEC_DEFAULT)[:-1], "", "not valid YAML or JSON"),
    ("tab-indent", "name: x\nvehicle:\n\tL_f: 1\n", "", "not valid YAML or JSON"),
    ("two-documents", GOOD_YAML + "---\n" + GOOD_YAML, "", "not valid YAML or JSON"),
]


@pytest.mark.parametrize("case_id, text, field_path, problem", BAD_TEXT, ids=[c[0] for c in BAD_TEXT])
def test_invalid_file_text(tmp_path, case_id, text, field_path, problem):
    path = _write(tmp_path, text, ".yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    prefix = f"{path}: {field_path}: " if field_path else f"{path}: "
    assert message.startswith(prefix), message
    assert problem in message, message
    assert "\n" not in message


def _missing(tmp_path):
    return tmp_path / "nope.yaml"


def _directory(tmp_path):
    return tmp_path


def _binary(tmp_path):
    path = tmp_path / "site.yaml"
    path.write_bytes(b"\xff\xfe\x00name")
    return path


# (case id, the file (made in tmp_path), expected message regex)
UNREADABLE = [
    pytest.param(_missing, r"nope\.yaml: scenario file not found$", id="missing"),
    pytest.param(_directory, "is a directory", id="directory"),
    pytest.param(_binary, "not a text file", id="binary"),
]


@pytest.mark.parametrize("make, message", UNREADABLE)
def test_unreadable_files(tmp_path, make, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(make(tmp_path))


# ---------------------------------------------------------------------------
# Through the command line
# ---------------------------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    # cwd = repository root so that `-m wl_drake` finds the package without installing it.
    return subprocess.run(
        [sys.executable, "-m", "wl_drake", *args], cwd=REPO, capture_output=True, text=True, timeout=1800
    )


@pytest.mark.parametrize("name", ["default", "quarry"])
def test_cli_validate_shipped(name):
    path = shipped_scenarios()[name]
    result = _cli("validate", "--scenario", str(path))
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    s = load_scenario(path)
    assert f"sha256:          {s.sha256()}" in result.stdout
    assert f"scenario:        {name}" in result.stdout
    for o in s.obstacles:
        assert o.name in result.stdout
    assert "loading pose" in result.stdout and "unloading pose" in result.stdout


def test_cli_validate_defaults_to_shipped_default():
    result = _cli("validate")
    assert result.returncode == 0, result.stderr
    assert load_scenario().sha256() in result.stdout


CLI_BAD = {
    "missing": (_delete("vehicle.L_f"), "vehicle.L_f"),
    "bool": (_set("planner.N", True), "planner.N"),
    "string-nan": (_set("obstacles[1].size[0]", "nan"), "obstacles[1].size[0]"),
    "clearance": (_set("loading_pose[0]", 1.0), "loading_pose"),
    "duplicate-name": (_set("obstacles[1].name", "pile"), "obstacles[1].name"),
}


@pytest.mark.parametrize("case_id", list(CLI_BAD))
def test_cli_invalid_scenario_one_line_exit_2(tmp_path, good, case_id):
    mutate, field_path = CLI_BAD[case_id]
    mutate(good)
    path = _write(tmp_path, good, ".yaml")
    result = _cli("validate", "--scenario", str(path))
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"wl-drake: error: {path}: {field_path}: ")
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("text", ["", "vehicle: {L_f: [1\n", "name: a\nname: b\n"])
def test_cli_unparsable_file_one_line_exit_2(tmp_path, text):
    path = _write(tmp_path, text, ".yaml")
    result = _cli("validate", "--scenario", str(path))
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"wl-drake: error: {path}: ")


@pytest.mark.parametrize("name", ["nosuch", "Default"])
def test_an_unknown_site_name_lists_the_shipped_ones(name):
    with pytest.raises(
        ScenarioError, match=rf"^{name}: not a scenario file, nor a shipped site \(default, paper, quarry\)$"
    ):
        load_scenario(name)


def test_cli_missing_file_one_line_exit_2(tmp_path):
    result = _cli("validate", "--scenario", str(tmp_path / "absent.json"))
    assert result.returncode == 2
    assert result.stderr == f"wl-drake: error: {tmp_path / 'absent.json'}: scenario file not found\n"


def test_cli_main_in_process(capsys, tmp_path):
    """main() returns the exit code instead of raising (as the console script needs)."""
    from wl_drake.cli import main

    assert main(["validate", "--scenario", "quarry"]) == 0
    assert "scenario:        quarry" in capsys.readouterr().out
    assert main(["validate", "--scenario", str(tmp_path / "x.yaml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
