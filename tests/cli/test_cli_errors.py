"""Issue 28 item 10: argparse's refusals are one line naming the command and the option meant."""

import pytest

from wl_drake import cli

pytestmark = pytest.mark.unit


def _refused(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as info:
        cli.main(list(argv))
    out, err = capsys.readouterr()
    assert info.value.code == 2, (info.value.code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and not out, err  # no usage before it
    return lines[0]


def test_a_misspelt_option_names_the_command_and_the_option_meant(capsys):
    # --out is missing too: the typo is what the user needs to hear about.
    line = _refused(capsys, "run", "--contoller", "lpv")
    assert line == "wl-drake run: error: unrecognized argument --contoller (did you mean --controller?)"


def test_several_misspelt_options_are_each_named(capsys):
    line = _refused(capsys, "compare", "--seeed=2", "--out", "x", "--plnat", "kinematic")
    assert line.startswith("wl-drake compare: error: unrecognized arguments ")
    assert "--seeed (did you mean --seed?)" in line and "--plnat (did you mean --plant?)" in line


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "--horizon", "0", "--out", "x"], ["wl-drake run: error: argument --horizon:", "positive"]),
        (["run", "--controller", "mpc", "--out", "x"], ["wl-drake run: error: argument --controller:", "'lpv'"]),
        (["sweep", "--n", "0", "--out", "x"], ["wl-drake sweep: error: argument --n:", "[1, "]),
        (["plot"], ["wl-drake plot: error:", "RUN_DIR"]),
        (["validate", "extra"], ["wl-drake validate: error: unexpected argument extra"]),
        (["rn"], ["wl-drake: error: argument COMMAND: invalid choice: 'rn'"]),
        (["--bogus", "validate"], ["wl-drake: error: unrecognized argument --bogus"]),
    ],
)
def test_a_bad_value_is_one_line_naming_the_option(capsys, argv, words):
    line = _refused(capsys, *argv)
    for w in words:
        assert w in line, line


def test_help_still_prints_the_usage_and_every_option(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", "--help"])
    out, err = capsys.readouterr()
    assert info.value.code == 0 and not err
    assert out.startswith("usage: wl-drake run ")
    assert "--controller" in out and "--sensor-dropout-rate P" in out and "show this help message" in out
