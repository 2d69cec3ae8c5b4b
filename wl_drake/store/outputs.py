"""Output folders written whole or not at all: checked before any work, staged, moved into place.

Every command that writes (plan, run, compare, burden, sweep, diagram, plot) writes through
one :class:`OutputDir`:

1. ``OutputDir(path, option="--out")`` checks the target at once, before any work: a path
   under a regular file, an existing file where a folder is wanted, or a folder that cannot
   be written is a :class:`~wl_drake.errors.UserError` naming the option (exit code 2).
   Nothing is created yet.
2. ``with OutputDir(...) as out:`` creates the folder if it is missing and a hidden staging
   folder (``.wl_drake-partial-*``) inside it; the job writes its files into ``out.staging``.
3. When the block ends normally the set is committed: ``manifest.json`` is rewritten as
   incomplete, each staged file is moved into place with :func:`os.replace` (atomic: the
   staging folder is on the same file system), the files of the folder's previous set (as
   its manifest listed them) that the new set lacks are removed, and ``manifest.json`` is
   written last with ``"complete": true``. An interrupt during the commit is held until it
   is done (:func:`deferred_interrupts`).
4. When the block raises (a failure, a Ctrl-C or SIGTERM), or ends with an interrupt pending
   (:func:`~wl_drake.errors.pending_interrupt`: one that a solver swallowed), the staging
   folder is removed, the folder's earlier set is left as it was, and a folder that
   ``__enter__`` created is removed again.

So a folder holding an earlier result ends with the old set intact or the new set whole,
never a mix. Logs that are written row by row and resumed (``sweep.csv``; a shift's
``cycles.csv``, ``paths.csv`` and ``shift_state.pkl``) are exempt from the move:
:meth:`OutputDir.live` returns their path in the folder itself and marks them ``unfinished``
in the manifest until the set is committed (a live file that was never written is left out of
the set). ``add=True`` (``diagram``, ``plot``) adds the new files to the folder's set instead of
replacing it.

``manifest.json``: the command line, the versions (wl_drake, Drake, Python), the scenario and
its sha256, the start and end times (UTC), the kind of set (``"shift"`` for ``operate``, whose
``--resume`` accepts only such a folder; null for the others), the files of the set, the
unfinished ones, and ``complete``, the last key.
"""

from __future__ import annotations

import contextlib
import datetime
import importlib.metadata
import json
import os
import platform
import secrets
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path

from wl_drake import strict_json
from wl_drake.errors import INTERRUPT_SIGNALS, Interrupted, UserError, pending_interrupt, raise_if_interrupted
from wl_drake.version import __version__

MANIFEST_NAME = "manifest.json"
STAGING_PREFIX = ".wl_drake-partial-"
"""Name prefix of the hidden staging folder inside a target folder."""


def drake_version() -> str:
    """The installed Drake's version, or "unknown"."""
    try:
        return importlib.metadata.version("drake")
    except Exception:  # noqa: BLE001 - a version string is informative only
        return "unknown"


@contextlib.contextmanager
def deferred_interrupts():
    """Hold an interrupt (SIGINT, SIGTERM) that arrives inside the block and raise it when the block is done.

    For steps that must not be cut in half: moving an output set into place, starting or
    closing a Dask cluster. The held signal then goes to the handler the block found (the
    CLI's raises :class:`~wl_drake.errors.Interrupted`; Python's default SIGINT handler a
    KeyboardInterrupt; SIGTERM's default ends the process). Outside the main thread (where
    Python cannot set handlers) the block runs unprotected.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in INTERRUPT_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
    if caught:
        signum = caught[0]
        handler = previous[signum]
        if callable(handler):
            handler(signum, None)
        elif handler is None or handler == signal.SIG_DFL:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            signal.raise_signal(signum)  # the default action, now that the block is done


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    p = Path(os.path.abspath(path))
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _folder_problem(path: Path) -> str | None:
    """Why ``path`` cannot be (made into) a writable folder, or None."""
    if os.path.lexists(path) and not path.is_dir():
        return "it exists and is not a folder"
    base = _first_existing(path)
    if not base.is_dir():
        return f"{base} is a file, not a folder"
    if not os.access(base, os.W_OK | os.X_OK):
        return f"permission denied on {base}"
    return None


def check_folder_target(path, option: str = "--out") -> Path:
    """Refuse (UserError, exit 2) a folder target that cannot be written; creates nothing."""
    if not str(path).strip():  # Path("") is the working folder: an empty option is a slip, not a choice
        raise UserError(f"{option}: an empty path (give the folder to write into)")
    path = Path(path)
    problem = _folder_problem(path)
    if problem:
        raise UserError(f"{option} {path}: cannot write there ({problem})")
    return path


def check_file_target(path, option: str) -> Path:
    """Refuse (UserError, exit 2) a file target that cannot be written; creates nothing."""
    if not str(path).strip():
        raise UserError(f"{option}: an empty path (give the file to write)")
    path = Path(path)
    if path.is_dir():
        problem = "it is a folder"
    elif os.path.lexists(path) and not os.access(path, os.W_OK):
        problem = "permission denied"
    else:
        problem = _folder_problem(path.parent)
        if problem == "it exists and is not a folder":
            problem = f"{path.parent} is a file, not a folder"
    if problem:
        raise UserError(f"{option} {path}: cannot write there ({problem})")
    return path


def _make_folders(path: Path, option: str) -> list[Path]:
    """Create ``path`` and its missing parents; returns the folders created, outermost first."""
    missing = []
    p = Path(path)
    while not os.path.lexists(p) and p != p.parent:
        missing.append(p)
        p = p.parent
    created = []
    try:
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
    except OSError as e:
        _remove_empty(created)
        raise UserError(f"{option} {path}: cannot write there ({e.strerror or e})") from None
    return created


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders (innermost first) that are empty; keep the others."""
    for d in reversed(folders):
        try:
            d.rmdir()
        except OSError:
            return  # not empty (or gone): its parents are not empty either


def _partial_name(path: Path) -> Path:
    """A hidden temporary name beside ``path``, in the same folder (so os.replace is atomic)."""
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.partial")


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``path`` under a temporary name in its folder and move it into place."""
    tmp = _partial_name(path)
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def staged_file(path, option: str):
    """A file target written whole or not at all (``--html FILE``): yields a temporary path
    beside ``path``; moved into place when the block ends normally, removed when it raises
    (with any parent folders made for it). Check the target first (:func:`check_file_target`)."""
    path = check_file_target(path, option)
    created = _make_folders(path.parent, option)
    tmp = _partial_name(path)
    try:
        yield tmp
        raise_if_interrupted()  # one swallowed on the way: the file may be cut short
        with deferred_interrupts():
            os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        _remove_empty(created)
        raise


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def read_manifest(folder) -> dict | None:
    """The ``manifest.json`` of ``folder`` when it is one of ours, else None."""
    try:
        doc = json.loads((Path(folder) / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or "wl_drake_version" not in doc or not isinstance(doc.get("files"), list):
        return None
    return doc


def _plain_names(names) -> list[str]:
    """The entries that name a file directly in the folder (never a path, never hidden)."""
    return [
        n
        for n in names
        if isinstance(n, str) and n and n == Path(n).name and not n.startswith(".") and n != MANIFEST_NAME
    ]


class OutputDir:
    """One command's output folder; see the module docstring for the protocol.

    Args:
        path: the target folder (created when missing, on ``__enter__``).
        option: how the command line names it, for messages (``--out``, ``RUN_DIR``).
        command_line: argv of the command, for the manifest (default: ``sys.argv``).
        scenario: the site the outputs belong to (``name`` and ``sha256()``), for the manifest.
        add: add the new files to the folder's set (``diagram``, ``plot``) instead of
            replacing the set (every other command).
        kind: what the set is, for the manifest (``"shift"``: a folder ``operate --resume``
            continues), or None.
    """

    def __init__(
        self,
        path,
        *,
        option: str = "--out",
        command_line=None,
        scenario=None,
        add: bool = False,
        kind: str | None = None,
    ):
        self.path = check_folder_target(path, option)
        self.option = option
        self.command_line = list(command_line) if command_line is not None else [Path(sys.argv[0]).name, *sys.argv[1:]]
        self.scenario = (scenario.name, scenario.sha256()) if scenario is not None else (None, None)
        self.add = add
        self.kind = kind
        self.files: list[str] = []
        """The names of the set, once committed (the manifest's ``files``)."""
        self._created: list[Path] = []
        self._staging: Path | None = None
        self._live: list[str] = []
        self._previous: dict | None = None
        self._started = None

    @property
    def staging(self) -> Path:
        """The hidden folder the job writes its files into (inside the ``with`` block only)."""
        if self._staging is None:
            raise RuntimeError("OutputDir.staging is only available inside its with block")
        return self._staging

    def final(self, path) -> Path:
        """Where a staged file (or a file name) ends up."""
        return self.path / Path(path).name

    def live(self, name: str) -> Path:
        """The path in the folder itself of a file written in place (a row-by-row log that a
        resumed command appends to); marked unfinished in the manifest until the commit."""
        if name not in self._live:
            self._live.append(name)
            self._write_manifest(complete=False, files=self._live)
        return self.path / name

    def __enter__(self) -> OutputDir:
        self._started = _utc_now()
        self._previous = read_manifest(self.path)
        self._created = _make_folders(self.path, self.option)
        try:
            self._staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.path))
        except OSError as e:
            _remove_empty(self._created)
            raise UserError(f"{self.option} {self.path}: cannot write there ({e.strerror or e})") from None
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        with deferred_interrupts():
            if exc_type is not None:
                self._discard()
                return False
            if pending_interrupt() is not None:
                # An interrupt that something on the way swallowed (a solver callback's): the
                # set may be cut short, so the earlier one stays.
                self._discard()
                raise Interrupted(pending_interrupt())
            try:
                self._commit()
            except OSError as e:  # e.g. a folder where a file of the set goes; the manifest says incomplete
                self._discard()
                raise UserError(
                    f"{self.option} {self.path}: cannot move the outputs into place ({e.strerror or e}: {e.filename})"
                ) from None
        return False

    def _previous_files(self) -> list[str]:
        old = self._previous or {}
        return _plain_names(list(old.get("files", [])) + list(old.get("replacing", [])))

    def _write_manifest(self, *, complete: bool, files) -> None:
        previous = self._previous_files()
        doc = {
            "command_line": self.command_line,
            "wl_drake_version": __version__,
            "drake_version": drake_version(),
            "python": platform.python_version(),
            "scenario": self.scenario[0],
            "scenario_sha256": self.scenario[1],
            "kind": self.kind,
            "started": self._started,
            "finished": _utc_now() if complete else None,
            "files": sorted(set(files) | (set(previous) if self.add else set())),
            "unfinished": [] if complete else list(self._live),
        }
        if not complete and not self.add:
            doc["replacing"] = [n for n in previous if n not in set(files)]
        if self.add and self._previous:
            earlier = [e for e in self._previous.get("earlier", []) if isinstance(e, dict)]
            last = {k: self._previous.get(k) for k in ("command_line", "started", "finished")}
            doc["earlier"] = (earlier + [last])[-20:]  # the commands whose files the folder holds
        doc["complete"] = complete  # the last key, as the manifest is the last file
        write_text_atomic(self.path / MANIFEST_NAME, strict_json.dumps(doc, indent=1))

    def _commit(self) -> None:
        staged = sorted(p.name for p in self.staging.iterdir())
        files = sorted(set(staged) | {n for n in self._live if (self.path / n).is_file()})
        self._write_manifest(complete=False, files=files)
        for name in staged:
            os.replace(self.staging / name, self.path / name)
        if not self.add:
            for name in self._previous_files():
                if name not in files and (self.path / name).is_file():
                    (self.path / name).unlink()
        shutil.rmtree(self.staging, ignore_errors=True)
        self._staging = None
        self._write_manifest(complete=True, files=files)
        self.files = sorted(set(files) | (set(self._previous_files()) if self.add else set()))

    def _discard(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
        _remove_empty(self._created)
