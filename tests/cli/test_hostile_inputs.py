"""Hostile inputs: scenario documents near the schema, hostile but valid sites, bad CLI arguments.

The contract under test: bad input ends in a :class:`ScenarioError` (a UserError) whose
message is one line, or through the CLI in exit code 2 with one stderr line and no
traceback; a valid but hard site ends in a verified plan or a PlanningError (exit 3). Never
an unhandled exception, never a hang.

The documents are a valid default site mutated by hypothesis: keys dropped and added,
values replaced by random JSON values, extreme floats (nan, inf, 1e308, -0.0, subnormals),
huge sizes and counts, obstacles placed over the poses, wrong types, and (as raw YAML text)
duplicate keys and non-string keys.
"""

import copy
import json
import math
import pathlib
import re
import subprocess
import sys
import tempfile

import numpy as np
import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from wl_drake.errors import PlanningError  # noqa: E402
from wl_drake.model import axle_points, signed_distance  # noqa: E402
from wl_drake.planning import PlannerOptions, plan_cycle, verify_half  # noqa: E402
from wl_drake.site import (  # noqa: E402
    Scenario,
    ScenarioError,
    default_scenario_path,
    describe_scenario,
    load_scenario,
    scenario_from_dict,
)

pytestmark = pytest.mark.system

DEFAULT_DOC = json.loads(default_scenario_path().read_text())

EXTREME_FLOATS = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1.7976931348623157e308,
    -0.0,
    0.0,
    5e-324,
    -5e-324,
    1e-300,
    2.0**53 + 1,
    0.1,
]
"""Floats that break naive arithmetic: non-finite, overflow on the next operation, signed
zero, subnormals, beyond exact integers."""

# Field names seen in the schema, so that "added" keys are often plausible typos or misplaced fields.
SCHEMA_KEYS = [
    "name",
    "vehicle",
    "loading_pose",
    "unloading_pose",
    "obstacles",
    "safety_distance",
    "planner",
    "L_f",
    "L_r",
    "v_max",
    "gdot_max",
    "gamma_max",
    "a_max",
    "gddot_max",
    "width",
    "rear_overhang",
    "front_overhang",
    "center",
    "size",
    "yaw",
    "N",
    "Ts",
    "l_f",
    "Name",
    "obstacle",
    "",
]

# No lone surrogates: the documents are also written to UTF-8 files.
_text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
_scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.integers(min_value=-(10**40), max_value=10**40)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from(EXTREME_FLOATS)
    | _text
)
json_values = st.recursive(
    _scalars,
    lambda inner: (
        st.lists(inner, max_size=6) | st.dictionaries(st.sampled_from(SCHEMA_KEYS) | _text, inner, max_size=5)
    ),
    max_leaves=12,
)
"""Random JSON-like values (plus nan/inf, which JSON lacks but YAML has)."""

# Factories, not values: a mutation must never alter an object shared between examples.
huge_values = st.sampled_from(
    [
        lambda: [1.0] * 100_000,  # a pose or size of 10^5 numbers
        lambda: "x" * 1_000_000,  # a 1 MB name
        lambda: 10**400,  # an int no float can hold
        lambda: 10**300,  # an int that is a float only just (1e300)
        lambda: 2**63,  # just past int64 (Drake's int fields)
        lambda: [[1e308, 1e308]] * 3,
        lambda: {"k" * 1000: 1},
    ]
).map(lambda make: make())


def _paths(node, prefix=()):
    """Every (path to a container, key) of the document, parents before children."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:8]):  # a list of 10^5 numbers is no more interesting at index 9
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


def _get(doc, path):
    node = doc
    for k in path:
        node = node[k]
    return node


def _parent(doc, path):
    return _get(doc, path[:-1])


def _covering_obstacle(doc, draw):
    """An obstacle over the rear axle, joint or front axle of a pose (when the poses still parse)."""
    try:
        s = scenario_from_dict(copy.deepcopy(DEFAULT_DOC))
        pose = getattr(s, draw(st.sampled_from(["loading_pose", "unloading_pose"])))
        point = axle_points(pose, s.vehicle)[draw(st.integers(0, 2))]
    except ScenarioError:  # pragma: no cover - the default document is valid
        point = (0.0, 0.0)
    size = draw(st.sampled_from([0.1, 1.0, 5.0, 1e308]))
    return {
        "name": draw(st.sampled_from(["pile", "cover", "truck"])),
        "center": [float(point[0]) + draw(st.floats(-0.5, 0.5)), float(point[1])],
        "size": [size, size],
        "yaw": draw(st.sampled_from([0.0, 0.3, -0.0, 1e308])),
    }


@st.composite
def mutated_documents(draw, max_mutations=4):
    """The valid default document with 0 .. ``max_mutations`` random mutations."""
    doc = copy.deepcopy(DEFAULT_DOC)
    for _ in range(draw(st.integers(0, max_mutations))):
        paths = _paths(doc)
        op = draw(st.sampled_from(["drop", "add", "replace", "replace", "extreme", "huge", "cover", "obstacles"]))
        if op == "cover":
            if isinstance(doc.get("obstacles"), list):
                doc["obstacles"].append(_covering_obstacle(doc, draw))
            continue
        if op == "obstacles" and isinstance(doc.get("obstacles"), list):
            # Many obstacles (far away, valid) or one repeated name.
            k = draw(st.sampled_from([2, 500]))
            doc["obstacles"] += [
                {"name": f"rock{i}" if k > 2 else "pile", "center": [100.0 + 3 * i, -50.0], "size": [1.0, 1.0]}
                for i in range(k)
            ]
            continue
        if op == "add":
            containers = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
            node = _get(doc, draw(st.sampled_from(containers)))
            node[draw(st.sampled_from(SCHEMA_KEYS) | _text)] = draw(json_values)
            continue
        if not paths:
            continue
        path = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        if op == "drop":
            if isinstance(parent, list):
                parent.pop(path[-1])
            else:
                del parent[path[-1]]
        elif op == "replace":
            parent[path[-1]] = draw(json_values)
        elif op == "extreme":
            parent[path[-1]] = draw(st.sampled_from(EXTREME_FLOATS))
        else:
            parent[path[-1]] = draw(huge_values)
    return doc


def _check_outcome(load):
    """``load()`` returns a Scenario or raises a ScenarioError of one line; returns the scenario or None."""
    try:
        s = load()
    except ScenarioError as e:
        msg = str(e)
        assert msg.strip() and "\n" not in msg and "\r" not in msg, repr(msg)
        return None
    assert isinstance(s, Scenario)
    # A valid scenario is usable: it describes itself, hashes, and its plain form loads back equal.
    assert describe_scenario(s)
    again = scenario_from_dict(s.to_dict())
    assert again.sha256() == s.sha256()
    return s


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated_documents())
def test_mutated_documents_validate_or_fail_in_one_line(doc):
    _check_outcome(lambda: scenario_from_dict(doc))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(json_values)
def test_random_json_values_as_the_whole_document(doc):
    _check_outcome(lambda: scenario_from_dict(doc))


def _duplicate_key_text(doc: dict, draw) -> str:
    """Block YAML of ``doc`` with one key written twice (at the top, or inside ``vehicle``/``planner``)."""
    text = yaml.safe_dump(doc, sort_keys=False)
    where = draw(st.sampled_from(["top", "vehicle", "planner", "json"]))
    if where == "top" and doc:
        key = draw(st.sampled_from(list(doc)))
        # JSON quoting keeps a random key (control characters and all) a valid YAML scalar.
        return text + f"{json.dumps(key)}: {json.dumps(doc[key], allow_nan=True)}\n"
    if where == "json":
        return json.dumps(doc, allow_nan=True).replace('{"name": ', '{"name": "twice", "name": ', 1)
    if isinstance(doc.get(where), dict) and doc[where]:
        key = draw(st.sampled_from(list(doc[where])))
        return text.replace(f"{where}:\n", f"{where}:\n  {key}: 1.0\n", 1)
    return text


@st.composite
def scenario_texts(draw):
    """A mutated document as text: JSON (nan written NaN), block YAML (.nan), or with a duplicate key,
    a non-string key, a truncated tail or random bytes spliced in."""
    doc = draw(mutated_documents(max_mutations=2))
    form = draw(st.sampled_from(["json", "yaml", "duplicate", "int_key", "truncated", "splice"]))
    if form == "json":
        return json.dumps(doc, allow_nan=True)
    if form == "duplicate":
        return _duplicate_key_text(doc, draw)
    text = yaml.safe_dump(doc, sort_keys=False)
    if form == "int_key":
        return text + f"{draw(st.integers(-3, 3))}: {draw(st.integers())}\n"
    if form == "truncated":
        return text[: draw(st.integers(0, len(text)))]
    if form == "splice":
        i = draw(st.integers(0, len(text)))
        return (
            text[:i]
            + draw(
                st.sampled_from(
                    [
                        "\t",
                        ": :",
                        "- [",
                        "{",
                        "&a",
                        "*a",
                        "!!python/object:os.system",
                        "\x00",
                        "\x07",
                        "%YAML 1.1\n",
                        "---\n",
                        "\ufeff",
                        "\u00e9",
                    ]
                )
            )
            + text[i:]
        )
    return text


@pytest.mark.slow  # 31 s: 200 examples, each a file
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_texts())
def test_scenario_files_load_or_fail_in_one_line(text):
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "site.yaml"
        path.write_text(text, encoding="utf-8")
        _check_outcome(lambda: load_scenario(path))


# (case id, input, expected message regex): a dict goes to scenario_from_dict, a str is written to a
# file for load_scenario. The last two are defects the property tests found (fixed in scenario.py,
# ea2a242): float(10**400) raises OverflowError, which the validator used to let out; PyYAML's reader
# rejects NUL when the loader is created, which used to happen outside the try.
BAD_SCENARIOS = [
    pytest.param(
        yaml.safe_dump(DEFAULT_DOC, sort_keys=False) + "safety_distance: 2.0\n",
        r"safety_distance: duplicate key \(line \d+ and line \d+\)",
        id="duplicate-key-names-both-lines",
    ),
    pytest.param(
        {**copy.deepcopy(DEFAULT_DOC), "safety_distance": 10**400},
        r"^<dict>: safety_distance: expected a finite number, got an integer of 401 digits$",
        id="int-beyond-the-float-range",
    ),
    pytest.param(
        yaml.safe_dump(DEFAULT_DOC, sort_keys=False).replace("name: default", "name: de\x00fault"),
        r"site\.yaml: not valid YAML or JSON",
        id="forbidden-nul-character",
    ),
]


@pytest.mark.parametrize("document, message", BAD_SCENARIOS)
def test_bad_scenario_is_a_one_line_scenario_error(tmp_path, document, message):
    if isinstance(document, dict):
        load = lambda: scenario_from_dict(document)  # noqa: E731
    else:
        path = tmp_path / "site.yaml"
        path.write_text(document)
        load = lambda: load_scenario(path)  # noqa: E731
    with pytest.raises(ScenarioError, match=message) as info:
        load()
    assert "\n" not in str(info.value)


def _run_cli(*args: str, timeout: float = 1800, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wl_drake", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd
    )


def _assert_clean_exit_2(r: subprocess.CompletedProcess, *, argparse_error: bool = False) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    if argparse_error:  # argparse's own format: a usage line (or several) then "prog cmd: error: ..."
        assert "error:" in r.stderr
    else:
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("wl-drake: error: "), r.stderr


@pytest.mark.slow  # 11 s: 15 examples, each a CLI process
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_texts())
def test_cli_validate_exits_0_or_2_in_one_line(text):
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "site.yaml"
        path.write_text(text, encoding="utf-8")
        r = _run_cli("validate", "--scenario", str(path))
    if r.returncode == 0:
        # stderr may hold numpy's RuntimeWarning when an absurd but valid site (a centre at
        # 1e308) overflows a clearance to inf; that is noise, not a failure to handle input.
        assert "OK: scenario is valid" in r.stdout and "Traceback" not in r.stderr
    else:
        _assert_clean_exit_2(r)


# ---------------------------------------------------------------------------
# Defects the property tests found (fixed in scenario.py, ea2a242), pinned as plain cases
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("defect", ["int_beyond_float", "nul_character"])
def test_cli_found_defects_exit_2(tmp_path, defect):
    path = tmp_path / "site.yaml"
    if defect == "int_beyond_float":
        path.write_text(json.dumps({**DEFAULT_DOC, "safety_distance": 10**400}))
    else:
        path.write_text("name: a\x00\n")
    _assert_clean_exit_2(_run_cli("validate", "--scenario", str(path)))


# ---------------------------------------------------------------------------
# Hostile but valid sites through the planner: each has a stated outcome
# ---------------------------------------------------------------------------


def _site(**changes) -> dict:
    doc = copy.deepcopy(DEFAULT_DOC)
    doc.update(changes)
    return doc


def _moved(doc: dict, *, shift=(0.0, 0.0), turn: float = 0.0, mirror: bool = False) -> dict:
    """``doc`` with its poses and obstacles mirrored (y -> -y) if ``mirror``, turned by ``turn`` rad
    about the origin, then shifted by ``shift`` (m): the same site in other coordinates."""
    doc = copy.deepcopy(doc)
    c, s = math.cos(turn), math.sin(turn)
    sign = -1.0 if mirror else 1.0

    def point(x, y):
        y = sign * y
        return [c * x - s * y + shift[0], s * x + c * y + shift[1]]

    for key in ("loading_pose", "unloading_pose"):
        x, y, theta, gamma = doc[key]
        doc[key] = [*point(x, y), sign * theta + turn, sign * gamma]
    for o in doc["obstacles"]:
        o["center"] = point(*o["center"])
        o["yaw"] = sign * o.get("yaw", 0.0) + turn
    return doc


HOSTILE_SITES = {
    # A 3 m wall across the middle of the straight line from the loading to the unloading
    # pose, perpendicular to it; the way round is to the west (towards the pile it is too narrow).
    "gap": _site(
        obstacles=DEFAULT_DOC["obstacles"]
        + [{"name": "wall", "center": [1.85, 3.25], "size": [3.0, 0.6], "yaw": math.atan2(6.5, 3.7) - math.pi / 2}]
    ),
    # Three steps per half: far too few to turn around.
    "tiny_N": _site(planner={"N": 3, "Ts": 0.2}),
    # The truck 60 m up the road (the pose must keep its clearances: move the truck too).
    "far_truck": _site(
        unloading_pose=[3.7, 60.0, math.pi / 2, 0.0],
        obstacles=[
            DEFAULT_DOC["obstacles"][0],
            {"name": "truck", "center": [3.7, 65.7], "size": [9.0, 2.6], "yaw": math.pi, "bucket_may_enter": True},
        ],
    ),
    # The default site mirrored: the cycle turns right instead of left.
    "mirrored": _moved(DEFAULT_DOC, mirror=True),
    # Turned by 2.5 rad: the unloading heading is 4.07 rad, beyond pi (written unwrapped).
    "turned_past_pi": _moved(DEFAULT_DOC, turn=2.5),
    # 70 km from the origin (within the format's +-1e6 m): positions lose ~1e-11 m of precision.
    "far_from_origin": _moved(DEFAULT_DOC, shift=(5e4, -5e4)),
    # A 1 mm safety distance: the clearance constraints are nearly the obstacles themselves.
    "tight_safety": _site(safety_distance=1e-3),
}

PLANS = "plans"
HOSTILE_SITE_OUTCOMES = {
    # IPOPT finds no way round the wall (local infeasibility after ~125 iterations). A planner that
    # finds the western way round changes this entry to PLANS.
    "gap": r"^planning pile_to_truck failed: .*no room for a reverse-then-forward path",
    "tiny_N": r"^planning pile_to_truck failed: .*N Ts = 0\.6 s is too short.*raise planner\.N or planner\.Ts",
    # Infeasible (even the straight line needs 3.0 m/s > v_max = 2.5 m/s); the 200-iteration limit
    # ends it first (with the default limit IPOPT reports local infeasibility after ~1500 iterations).
    "far_truck": r"^planning pile_to_truck failed: .*iteration limit \(200\)",
    "mirrored": PLANS,
    "turned_past_pi": PLANS,
    "far_from_origin": PLANS,
    "tight_safety": PLANS,
}
"""Per hostile site: ``PLANS`` (a plan that verifies against the site) or the regex of its
PlanningError. A site that stops planning fails the test; so does one that starts to (update the
table then, saying why)."""

_SLOW_SITES = {"gap", "far_truck", "tight_safety", "far_from_origin", "turned_past_pi", "mirrored"}
"""The sites whose planner run takes over ~4 s here (5-9 s, 2026-12-24; the others 1-3 s)."""


def test_every_hostile_site_has_a_stated_outcome():
    assert sorted(HOSTILE_SITE_OUTCOMES) == sorted(HOSTILE_SITES)
    assert PLANS in HOSTILE_SITE_OUTCOMES.values()  # some must plan, not only fail


@pytest.mark.parametrize(
    "name, expected",
    [
        pytest.param(name, expected, id=name, marks=[pytest.mark.slow] if name in _SLOW_SITES else [])
        for name, expected in sorted(HOSTILE_SITE_OUTCOMES.items())
    ],
)
def test_hostile_site_has_its_stated_outcome(name, expected):
    """In process with a 200-iteration limit (the CLI has no flag for it), so each case is a
    few seconds: a site that must plan gives a plan that verifies against the site; one that must
    fail gives a one-line PlanningError with the stated message."""
    scenario = scenario_from_dict(HOSTILE_SITES[name])  # hostile, but valid
    try:
        plan = plan_cycle(scenario, PlannerOptions(max_iterations=200))
    except PlanningError as e:
        assert expected != PLANS, f"{name} must plan but did not: {e}"
        assert re.search(expected, str(e)), (name, str(e))
        assert "\n" not in str(e)
        return
    assert expected == PLANS, f"{name} planned, but HOSTILE_SITE_OUTCOMES expects {expected!r}: update the table"
    rects = scenario.rectangles()
    ends = [(scenario.loading_pose, scenario.unloading_pose), (scenario.unloading_pose, scenario.loading_pose)]
    for half, (a, b) in zip(plan.halves, ends):
        check = verify_half(half, a, b, scenario.vehicle, rects, scenario.safety_distance)
        # The constraints the planner promises (the Y shape itself is not a constraint).
        hard = [v for v in check.violations() if "cusp" not in v and "reverse" not in v]
        assert hard == [], (name, hard)


def test_cli_plan_on_a_tiny_horizon_exits_3(tmp_path):
    """Through the CLI (default iteration limit): N = 3 is tiny, so this is fast; the site must not
    plan (HOSTILE_SITE_OUTCOMES), so the exit code is 3 with the stated message."""
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(HOSTILE_SITES["tiny_N"]))
    r = _run_cli("plan", "--scenario", str(path), "--out", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 3, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wl-drake: error: planning "), r.stderr
    assert re.search(HOSTILE_SITE_OUTCOMES["tiny_N"], lines[0].removeprefix("wl-drake: error: ")), lines[0]


# ---------------------------------------------------------------------------
# Hostile command-line arguments
# ---------------------------------------------------------------------------


ARGPARSE_CASES = {
    "negative horizon": ["run", "--horizon", "-5"],
    "zero horizon": ["run", "--horizon", "0"],
    "unknown controller": ["run", "--controller", "mpc9000"],
    "nan offset": ["run", "--lateral-offset", "nan"],
    "inf offset": ["run", "--lateral-offset", "-inf"],
    "failure rate 1.5": ["run", "--inject-solver-failure-rate", "1.5"],
    "dropout rate -0.1": ["run", "--sensor-dropout-rate", "-0.1"],
    "sweep n 0": ["sweep", "--n", "0"],
    "sweep workers -1": ["sweep", "--workers", "-1"],
    "sweep unknown controller": ["sweep", "--controllers", "lpv", "pid"],
}


@pytest.mark.parametrize("case", sorted(ARGPARSE_CASES))
def test_bad_arguments_are_argparse_errors(tmp_path, case):
    r = _run_cli(*ARGPARSE_CASES[case], "--out", str(tmp_path / "o"))
    _assert_clean_exit_2(r, argparse_error=True)


# Commands whose --out, --plan and --scenario are checked (with the arguments they need besides).
OUT_COMMANDS = {"run": ["run"], "plan": ["plan"], "sweep": ["sweep", "--workers", "0", "--n", "1"]}


@pytest.mark.parametrize("command", sorted(OUT_COMMANDS))
def test_unwritable_out_is_one_line(tmp_path, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    r = _run_cli(*OUT_COMMANDS[command], "--out", str(blocker / "sub"))
    _assert_clean_exit_2(r)
    assert "cannot write there" in r.stderr


@pytest.mark.parametrize("command", sorted(OUT_COMMANDS))
def test_an_empty_out_is_refused_not_the_working_folder(tmp_path, command):
    r = _run_cli(*OUT_COMMANDS[command], "--out", "", cwd=tmp_path)
    _assert_clean_exit_2(r)
    assert "--out: an empty path" in r.stderr and list(tmp_path.iterdir()) == []


# (case id, plan.json content): files that are not plans.
NOT_PLANS = [
    pytest.param(default_scenario_path().read_text(), id="a-scenario"),
    pytest.param("{not json", id="broken-json"),
    pytest.param("[]", id="a-list"),
    pytest.param('{"halves": 3}', id="halves-not-a-list"),
]


@pytest.mark.parametrize("content", NOT_PLANS)
def test_plan_that_is_not_a_plan_is_one_line(tmp_path, content):
    bad = tmp_path / "plan.json"
    bad.write_text(content)
    r = _run_cli("run", "--plan", str(bad), "--out", str(tmp_path / "o"), "--quiet")
    _assert_clean_exit_2(r)
    assert "not a plan file" in r.stderr or "cannot read plan" in r.stderr


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_plan_of_another_scenario_is_one_line(tmp_path, default_plan_file, command):
    r = _run_cli(
        *OUT_COMMANDS[command],
        "--scenario",
        "quarry",
        "--plan",
        default_plan_file,
        "--out",
        str(tmp_path / "o"),
        "--quiet",
    )
    _assert_clean_exit_2(r)
    assert "plan was made for scenario 'default'" in r.stderr


def test_missing_plan_file_is_one_line(tmp_path):
    r = _run_cli("run", "--plan", str(tmp_path / "nope.json"), "--out", str(tmp_path / "o"), "--quiet")
    _assert_clean_exit_2(r)


def test_the_gap_site_blocks_the_straight_line():
    """The wall really lies across the segment between the two rear-axle poses (else the case is moot)."""
    s = scenario_from_dict(HOSTILE_SITES["gap"])
    wall = s.rectangles()[-1]
    a, b = np.asarray(s.loading_pose[:2]), np.asarray(s.unloading_pose[:2])
    d = [float(signed_distance(a + t * (b - a), wall)) for t in np.linspace(0.0, 1.0, 101)]
    assert min(d) < 0.0 < min(d[0], d[-1])
