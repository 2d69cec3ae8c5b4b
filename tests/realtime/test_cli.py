"""``wl-drake serve``, ``machine`` and ``replay`` refuse bad input with one line and exit 2, before
they open the bus or create a folder (in-process: no message is sent, ``memq://`` where a URL is needed)."""

import pytest

from wl_drake.cli import main

pytestmark = pytest.mark.unit


def _one_line_error(capsys, argv, code=2):
    try:
        got = main(argv)
    except SystemExit as e:  # argparse's refusals exit from the parser
        got = e.code
    assert got == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wl-drake"), err
    return err[0]


@pytest.mark.parametrize(
    "argv, said",
    [
        (["machine", "--duration", "0", "--lcm-url", "memq://"], "--duration: must be a positive number"),
        (["machine", "--duration", "1", "--inject-latency", "5", "--lcm-url", "memq://"], "--inject-latency: must be"),
        (["machine", "--duration", "1", "--inject-loss", "1.5"], "--inject-loss: must be a probability"),
        (["machine", "--duration", "1", "--lcm-url", "bogus://x"], "--lcm-url bogus://x: LCM cannot open it"),
        (
            ["machine", "--duration", "1", "--lateral-offset", "40", "--lcm-url", "memq://"],
            "--lateral-offset: must be in",
        ),
    ],
    ids=["duration", "latency", "loss", "url", "offset"],
)
def test_machine_refuses_bad_input_in_one_line(capsys, tmp_path, argv, said):
    out = tmp_path / "out"
    line = _one_line_error(capsys, [*argv, "--out", str(out)])
    assert said in line
    assert not out.exists()


def test_serve_refuses_a_missing_plan_and_a_bad_url(capsys, tmp_path, default_plan_file):
    assert "no-plan.json" in _one_line_error(capsys, ["serve", "--plan", str(tmp_path / "no-plan.json")])
    line = _one_line_error(capsys, ["serve", "--plan", default_plan_file, "--lcm-url", "udpm://999.1.1.1:7667"])
    assert "LCM cannot open it" in line and "999.1.1.1" in line


def test_replay_refuses_what_is_not_a_log(capsys, tmp_path):
    out = tmp_path / "out"
    assert "no such log file" in _one_line_error(capsys, ["replay", str(tmp_path / "none.lcmlog"), "--out", str(out)])
    text = tmp_path / "text.lcmlog"
    text.write_text("not a log\n")
    assert str(text) in _one_line_error(capsys, ["replay", str(text), "--out", str(out)])
    assert not out.exists()
