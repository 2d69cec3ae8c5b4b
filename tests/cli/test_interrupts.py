"""An interrupt ends every command the same way (issue 28, items 1 and 8).

SIGINT (a Ctrl-C at a terminal, which goes to the whole foreground process group) or SIGTERM
(``kill``, ``timeout``): one line on stderr, exit code 130 or 143, the staging folder removed and
the folder's earlier set byte for byte as it was, whichever solver or Python callback was running
(:mod:`wl_drake.errors`). Item 1: a Ctrl-C inside SNOPT's constraint callback came back as a
RuntimeError, the tracker booked it as a failed step, and the run went on to write over the earlier
results with exit 0. Item 8: SIGTERM killed the process with its staging folder left behind.

The commands run as child processes in a session of their own, with SIGINT's and SIGTERM's
default dispositions set in the child (a background job of a script inherits SIGINT ignored),
and the signal goes to the child's process group when the test sees a progress line.
"""

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram, SnoptSolver

from wl_drake.errors import Interrupted, interrupts_raised, pending_interrupt
from wl_drake.optim import solve
from wl_drake.store import MANIFEST_NAME, OutputDir
from wl_drake.store.outputs import STAGING_PREFIX, deferred_interrupts

pytestmark = pytest.mark.system

GUARD_S = 600.0
"""Wall time after which a child still running is killed: a guard against a hang, not a measurement."""

PROGRESS = re.compile(r": t = .* s$| seed \d+ \(\d+/\d+\) \.\.\.$")
"""Progress lines of run and compare (stderr), the ones besides the error line."""

MESSAGE = {signal.SIGINT: "wl-drake: error: interrupted", signal.SIGTERM: "wl-drake: error: terminated (SIGTERM)"}


def _default_dispositions() -> None:
    """In the child before exec: SIGINT and SIGTERM at their defaults, whatever the test runner inherited."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


def _start(argv, stdout) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "wl_drake", *map(str, argv)],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_dispositions,
    )


def _run_to_the_end(argv, tmp_path) -> None:
    with open(tmp_path / "stdout.txt", "w") as out:
        proc = _start(argv, out)
        _, err = proc.communicate(timeout=GUARD_S)
    assert proc.returncode == 0, err


def _interrupt(argv, marker: str, sig: int, tmp_path) -> tuple[int, list[str]]:
    """Start ``wl-drake argv``, send ``sig`` to its process group once a stderr line holds ``marker``;
    returns the exit code and the stderr lines from then on (``marker``'s not included)."""
    with open(tmp_path / "stdout.txt", "w") as out:
        proc = _start(argv, out)
        guard = threading.Timer(GUARD_S, lambda: os.killpg(proc.pid, signal.SIGKILL))
        guard.start()
        try:
            lines = []
            for line in proc.stderr:
                lines.append(line.rstrip("\n"))
                if marker in line:
                    break
            assert proc.poll() is None, f"ended before {marker!r}: {lines}"
            os.killpg(proc.pid, sig)
            lines = proc.stderr.read().splitlines()  # to the end: the child closes stderr when it exits
            proc.wait()
        finally:
            guard.cancel()
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    return proc.returncode, lines


def _hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder``, hidden ones too."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _check_ended_as_interrupted(code: int, lines: list[str], sig: int) -> None:
    """Exit code 128 + sig, and after the signal one line on stderr besides progress lines, the last."""
    assert code == 128 + sig, lines
    assert [line for line in lines if not PROGRESS.search(line)] == [MESSAGE[sig]], lines
    assert lines[-1] == MESSAGE[sig]


@pytest.fixture(scope="module")
def earlier_run(default_plan_file, tmp_path_factory) -> Path:
    """A complete ``run`` folder (LPV-MPC, kinematic plant), made once for the module."""
    folder = tmp_path_factory.mktemp("earlier") / "run"
    _run_to_the_end(["run", "--plan", default_plan_file, "--out", folder, "--quiet"], folder.parent)
    return folder


@pytest.fixture(scope="module")
def earlier_compare(default_plan_file, tmp_path_factory) -> Path:
    """A complete ``compare`` folder (kinematic plant), made once for the module."""
    folder = tmp_path_factory.mktemp("earlier") / "compare"
    _run_to_the_end(
        ["compare", "--plant", "kinematic", "--plan", default_plan_file, "--out", folder, "--quiet"], folder.parent
    )
    return folder


def _copy(folder: Path, tmp_path: Path) -> tuple[Path, dict[str, str]]:
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    before = _hashes(out)
    assert MANIFEST_NAME in before and json.loads((out / MANIFEST_NAME).read_text())["complete"] is True
    return out, before


SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]
RUNS = [pytest.param("nl", [], id="nl-snopt"), pytest.param("lpv", [], id="lpv-clarabel")]


@pytest.mark.slow  # a closed loop cut short: 5-20 s
@pytest.mark.parametrize("sig", SIGNALS)
@pytest.mark.parametrize("controller, extra", RUNS)
def test_an_interrupted_run_leaves_the_earlier_run_intact(
    earlier_run, default_plan_file, tmp_path, controller, extra, sig
):
    """Items 1 and 8: ``run`` interrupted after its first progress line (NL-MPC then spends its time in
    SNOPT and its Python constraint callback): exit 130 / 143, the one line, the earlier run's files
    unchanged byte for byte and no staging folder."""
    out, before = _copy(earlier_run, tmp_path)
    code, lines = _interrupt(
        ["run", "--controller", controller, "--plant", "kinematic", "--plan", default_plan_file, "--out", out, *extra],
        ": t = ",
        sig,
        tmp_path,
    )
    _check_ended_as_interrupted(code, lines, sig)
    assert _hashes(out) == before
    assert not list(out.glob(STAGING_PREFIX + "*"))


@pytest.mark.slow  # a closed loop cut short: 5-20 s
@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_nl_mpc_on_ipopt_ends_the_same_way(earlier_run, default_plan_file, tmp_path, sig):
    """Item 1 with NL-MPC on IPOPT (``mpc.nl.solver: ipopt``), whose wrapper passes the interrupt on."""
    out, before = _copy(earlier_run, tmp_path)
    settings = tmp_path / "ipopt.yaml"
    settings.write_text("mpc: {nl: {solver: ipopt}}\n")
    code, lines = _interrupt(
        [
            "run",
            "--controller",
            "nl",
            "--plant",
            "kinematic",
            "--plan",
            default_plan_file,
            "--settings",
            settings,
            "--out",
            out,
        ],
        ": t = ",
        sig,
        tmp_path,
    )
    _check_ended_as_interrupted(code, lines, sig)
    assert _hashes(out) == before


@pytest.mark.slow  # a comparison cut short in its first or second tracker: 10-40 s
@pytest.mark.parametrize("sig", SIGNALS)
@pytest.mark.parametrize("label", ["NL-MPC", "LPV-MPC"])
def test_an_interrupted_compare_leaves_the_earlier_comparison_intact(
    earlier_compare, default_plan_file, tmp_path, label, sig
):
    """Items 1 and 8 for ``compare``: interrupted in the NL-MPC run (the first) or the LPV-MPC one (the
    second, after NL-MPC's has finished), the earlier comparison stays byte for byte."""
    out, before = _copy(earlier_compare, tmp_path)
    code, lines = _interrupt(
        ["compare", "--plant", "kinematic", "--plan", default_plan_file, "--out", out],
        f"{label} on the kinematic plant: t = ",
        sig,
        tmp_path,
    )
    _check_ended_as_interrupted(code, lines, sig)
    assert _hashes(out) == before
    assert not list(out.glob(STAGING_PREFIX + "*"))


@pytest.mark.slow  # a closed loop cut short: 5-10 s
@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_run_into_a_new_folder_leaves_no_folder(default_plan_file, tmp_path, sig):
    """Item 8: SIGTERM left a new ``--out`` holding only its staging folder; no folder now, its parents neither."""
    out = tmp_path / "new" / "out"
    code, lines = _interrupt(
        ["run", "--plant", "kinematic", "--plan", default_plan_file, "--out", out], ": t = ", sig, tmp_path
    )
    _check_ended_as_interrupted(code, lines, sig)
    assert not (tmp_path / "new").exists()


@pytest.mark.slow  # the planner cut short: 5-10 s
@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_plan_leaves_the_earlier_set_intact(earlier_run, tmp_path, sig):
    """The planner (IPOPT and its Python constraint callbacks) interrupted when it says it starts."""
    out, before = _copy(earlier_run, tmp_path)
    code, lines = _interrupt(["plan", "--out", out], "with IPOPT", sig, tmp_path)
    assert code == 128 + sig and lines == [MESSAGE[sig]], lines
    assert _hashes(out) == before


# ---------------------------------------------------------------------------
# In this process: the pieces, each with an interrupt raised where it matters
# ---------------------------------------------------------------------------


@pytest.fixture
def default_handlers():
    """Python's own SIGINT handler and SIGTERM's default for the test (a test runner started as a
    background job inherits SIGINT ignored, and :func:`interrupts_raised` keeps an ignored signal
    ignored); the handlers before it afterwards."""
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for s, handler in previous.items():
        signal.signal(s, signal.SIG_DFL if handler is None else handler)


def _program_interrupted_in_its_callback(sig: int) -> MathematicalProgram:
    """A small NLP whose Python constraint sends ``sig`` to this process at its third evaluation."""
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2)
    calls = []

    def circle(z):
        calls.append(1)
        if len(calls) == 3:
            signal.raise_signal(sig)
        return np.array([z[0] ** 2 + z[1] ** 2])

    prog.AddConstraint(circle, [1.0], [1.0], x)
    prog.AddCost(x[0] + x[1])
    return prog


@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupt_inside_snopts_callback_is_raised_by_solve(default_handlers, sig):
    """Item 1's cause: Drake's SNOPT wrapper turns the interrupt raised in a Python callback into a
    RuntimeError; :func:`wl_drake.optim.solve` raises it as the interrupt it was."""
    prog = _program_interrupted_in_its_callback(sig)
    with pytest.raises(RuntimeError, match="SNOPT"):  # what the wrapper makes of it, and why solve() is needed
        with interrupts_raised():
            SnoptSolver().Solve(prog, np.ones(2), None)
    prog = _program_interrupted_in_its_callback(sig)
    with pytest.raises(Interrupted) as raised, interrupts_raised():
        solve(SnoptSolver(), prog, np.ones(2), None)
    assert raised.value.exit_code == 128 + sig
    assert pending_interrupt() is None  # not left behind for what runs next in this process


def test_an_output_folder_is_not_committed_while_an_interrupt_is_pending(default_handlers, tmp_path):
    """An interrupt that something swallowed still keeps the new set out: the earlier set stays."""
    folder = tmp_path / "out"
    with OutputDir(folder, command_line=["test"]) as out:
        (out.staging / "a.txt").write_text("earlier")
    before = _hashes(folder)
    with pytest.raises(Interrupted), interrupts_raised(), OutputDir(folder, command_line=["test"]) as out:
        (out.staging / "a.txt").write_text("cut short")
        try:
            signal.raise_signal(signal.SIGTERM)
        except KeyboardInterrupt:
            pass  # swallowed, as a solver's wrapper may
    assert _hashes(folder) == before


def test_a_sigterm_during_the_commit_is_held_until_the_set_is_whole(default_handlers, tmp_path):
    """deferred_interrupts holds SIGTERM as it holds SIGINT; the CLI's handler then raises it."""
    with pytest.raises(Interrupted) as raised, interrupts_raised(), deferred_interrupts():
        signal.raise_signal(signal.SIGTERM)
        (tmp_path / "done").write_text("the block ran to its end")
    assert raised.value.exit_code == 143 and (tmp_path / "done").is_file()


@pytest.mark.slow  # 9-10 s each: a plugin imported from a fresh Drake
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_that_an_import_turns_into_an_error_ends_as_the_interrupt(
    default_handlers, monkeypatch, tmp_path, capsys, sig
):
    """An interrupt while a plugin's module is imported: pydrake's extension modules report it as
    ``ImportError: initialization failed``, which the registry would print as a plant that cannot be
    loaded (seen with ``timeout 2.5 wl-drake run --plant highfidelity``). The command ends as interrupted."""
    from wl_drake import plugins
    from wl_drake.cli.parser import main

    def import_cut_short(name):
        try:
            signal.raise_signal(sig)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    plugins.load.cache_clear()
    monkeypatch.setattr(plugins, "import_module", import_cut_short)
    try:
        code = main(["diagram", "--plant", "highfidelity", "--out", str(tmp_path / "d")])
    finally:
        plugins.load.cache_clear()
    assert code == 128 + sig
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        "wl-drake: error: interrupted" if sig == signal.SIGINT else "wl-drake: error: terminated (SIGTERM)"
    )
    assert not any("cannot be loaded" in line for line in err)
    assert pending_interrupt() is None
