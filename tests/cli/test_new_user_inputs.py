"""What a new user tripped over (issue 15, items 1, 2, 3, 7, 11): each input is refused where it is
read, in one line naming it, with exit 2 (3 for a plan that cannot be found), never a traceback."""

import json
import subprocess
import sys

import pytest

from wl_drake.errors import UserError
from wl_drake.planning import load_plan, verify_plan

pytestmark = pytest.mark.system


def wl_drake(*args, cwd, timeout=1800):
    return subprocess.run(
        [sys.executable, "-m", "wl_drake", *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


def assert_one_line_error(r, code: int, *words: str):
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    lines = [line for line in r.stderr.splitlines() if line.startswith("wl-drake: error:")]
    assert len(lines) == 1, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture(scope="module")
def plan_doc(tmp_path_factory, default_plan):
    """A saved default plan as JSON data (to edit) and where it lives."""
    path = default_plan.save(tmp_path_factory.mktemp("plan") / "plan.json")
    return json.loads(path.read_text())


def _edited(tmp_path, doc, edit):
    doc = json.loads(json.dumps(doc))
    edit(doc)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(doc))
    return path


def _set(*keys_and_value):
    *keys, value = keys_and_value

    def edit(doc):
        node = doc
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value

    return edit


# (id, edit of plan.json, words of the message): item 7, a loaded plan is re-verified
EDITED_PLANS = [
    ("negative-Ts", _set("Ts", -0.2), "Ts = -0.2 s, the site's planner.Ts is 0.2 s"),
    ("other-N", _set("N", 99), "not a plan file"),
    ("knot-moved", lambda d: d["halves"][0]["x"][30].__setitem__(0, 1000.0), "pile_to_truck: dynamics residual"),
    ("speed-too-high", lambda d: d["halves"][1]["u"][50].__setitem__(0, 9.0), "truck_to_pile:"),
    (
        "nan-knot",
        lambda d: d["halves"][1]["x"][5].__setitem__(1, float("nan")),
        "x[5][1]: expected a finite number".replace("[", r"\["),
    ),
    ("other-vehicle", _set("vehicle", "L_f", 2.0), "its vehicle differs"),
]


@pytest.mark.parametrize("case, edit, words", EDITED_PLANS, ids=[c[0] for c in EDITED_PLANS])
def test_an_edited_plan_is_refused_when_loaded(tmp_path, plan_doc, default_scenario, case, edit, words):
    path = _edited(tmp_path, plan_doc, edit)
    with pytest.raises(UserError, match=words.replace("(", r"\(").replace(")", r"\)")):
        load_plan(path, default_scenario)


def test_the_saved_plan_itself_verifies(default_plan, default_scenario):
    assert verify_plan(default_plan, default_scenario) == []


def test_run_refuses_an_edited_plan_before_simulating(tmp_path, plan_doc):
    path = _edited(tmp_path, plan_doc, _set("Ts", -0.2))
    r = wl_drake("run", "--plan", path, "--out", tmp_path / "run", cwd=tmp_path)
    assert_one_line_error(r, 2, str(path), "re-verification")
    assert not (tmp_path / "run" / "metrics.json").exists()


@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"\xff\xfe\x00\x00"], ids=["png", "utf32"])
def test_a_binary_plan_file_is_one_line(tmp_path, content):
    """Item 2: `run --plan plan.png` was a UnicodeDecodeError traceback."""
    path = tmp_path / "plan.png"
    path.write_bytes(content)
    r = wl_drake("run", "--plan", path, "--out", tmp_path / "run", cwd=tmp_path)
    assert_one_line_error(r, 2, str(path), "not a text file")


def test_an_absurd_horizon_is_refused_with_its_range(tmp_path, default_plan):
    """Item 1: `run --horizon 100000` asked numpy for 298 GiB."""
    path = default_plan.save(tmp_path / "plan.json")
    r = wl_drake("run", "--plan", path, "--horizon", "100000", "--out", tmp_path / "run", cwd=tmp_path)
    # Named as typed: the option, not the settings field it sets (a new user's walk, 2026-12-24).
    assert_one_line_error(r, 2, "--horizon: must be <= 200")
    r = wl_drake("run", "--plan", path, "--lateral-offset", "50", "--out", tmp_path / "run", cwd=tmp_path)
    assert_one_line_error(r, 2, "--lateral-offset: must be in [-10, 10]")


# (id, settings file text, words): item 3, plant parameters go through the one strict loader
BAD_SETTINGS = [
    (
        "negative-payload",
        "highfidelity: {mass: {payload_mass: -30000}}\n",
        "highfidelity.mass.payload_mass: must be >= 0",
    ),
    ("unknown-plant-field", "highfidelity: {mass: {payload: 3}}\n", "highfidelity.mass.payload: unknown field"),
    ("duplicate-key", "mpc: {horizon: 5}\nmpc: {horizon: 6}\n", "mpc: duplicate key"),
    ("string-number", "lateral_offset: '0.5'\n", "lateral_offset: expected a number, got string"),
    ("absurd-offset", "lateral_offset: 1e308\n", "lateral_offset: must be in [-10, 10]"),
    ("short-weights", "mpc: {Q: [1, 2]}\n", "mpc.Q: expected 4 numbers, got 2"),
    ("binary", b"\x00\xff\xfe", "not a text file"),
]


@pytest.mark.parametrize("case, text, words", BAD_SETTINGS, ids=[c[0] for c in BAD_SETTINGS])
def test_a_bad_settings_file_is_one_line(tmp_path, default_plan, case, text, words):
    plan = default_plan.save(tmp_path / "plan.json")
    settings = tmp_path / "settings.yaml"
    settings.write_bytes(text if isinstance(text, bytes) else text.encode())
    r = wl_drake(
        "run",
        "--plant",
        "highfidelity",
        "--plan",
        plan,
        "--settings",
        settings,
        "--out",
        tmp_path / "run",
        cwd=tmp_path,
    )
    assert_one_line_error(r, 2, str(settings), words)


def test_iteration_limit_hint_names_the_limit(tmp_path):
    """Item 11: `plan --max-iterations 5` said "move the poses apart", and Drake's warning leaked."""
    r = wl_drake("plan", "--max-iterations", "5", "--out", tmp_path / "p", "--quiet", cwd=tmp_path)
    assert_one_line_error(r, 3, "iteration limit (5)", "--max-iterations")
    assert "WARNING" not in r.stderr
    assert "move the poses apart" not in r.stderr
