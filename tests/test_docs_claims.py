"""What the docs claim, checked against the code (issue 15, items 15, 16, 20)."""

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from wl_drake.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
GUIDE = (ROOT / "docs" / "user_guide.md").read_text()
PLANT_DEFAULTS = {"run": "kinematic", "compare": "highfidelity", "diagram": "kinematic", "burden": "kinematic",
                  "sweep": "highfidelity"}
"""Each command's default plant, as the README states it."""


def _defaults(command: str) -> str:
    parser = build_parser()
    action = next(a for a in parser._subparsers._group_actions if a.choices)  # the subcommands
    return action.choices[command].get_default("plant")


@pytest.mark.parametrize("command, plant", PLANT_DEFAULTS.items())
def test_readme_states_each_command_s_default_plant(command, plant):
    """Item 15: the README said every command but compare defaulted to the kinematic plant; sweep does not."""
    assert _defaults(command) == plant
    text = " ".join(README.split())
    assert ("`compare` runs on the high-fidelity plant unless `--plant kinematic` is given, and so does `sweep`; "
            "`run`, `diagram` and `burden` default to the kinematic plant") in text, "README.md changed its claim"


def test_dask_is_a_dependency_and_the_guide_says_so():
    """Item 16: the user guide called dask optional while pyproject.toml requires it."""
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.startswith("dask[distributed]") for d in deps)
    assert "`dask[distributed]` is one of the dependencies, not an option" in GUIDE
    assert not re.search(r"dask[^.\n]*\boptional\b", GUIDE.replace("not an option", ""))


def test_the_guide_s_example_settings_track_on_the_highfidelity_plant(tmp_path, default_plan_file):
    """Item 20: the user guide's example settings file diverged on the high-fidelity plant."""
    block = re.search(r"An example, `my_settings.yaml`:\n\n```yaml\n(.*?)```", GUIDE, re.S)
    assert block, "the example settings block moved"
    settings = tmp_path / "my_settings.yaml"
    settings.write_text(block.group(1))
    r = subprocess.run([sys.executable, "-m", "wl_drake", "run", "--plant", "highfidelity", "--settings",
                        str(settings), "--plan", default_plan_file, "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    mean = float(re.search(r"mean \|e\| = ([0-9.]+) m", r.stdout).group(1))
    assert mean < 0.2, r.stdout  # the guide reports 0.101 m; diverged runs were above 1 m
