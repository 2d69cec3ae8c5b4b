"""Typed CSV tables that round-trip exactly: ``sweep.csv`` and a shift's ``cycles.csv``.

Both are appended one flushed row at a time (a killed job leaves at most a partial last line) and
read back by ``--resume``, whose checks compare values read against values recomputed: floats are
written as their shortest round-trip text (``repr``), so what is read is bit for bit what was
written.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wl_drake.errors import UserError


@dataclass(frozen=True)
class CsvSchema:
    """A table's columns in order and their types; a column in none of the sets is a float.
    An empty cell is None in every type."""

    name: str
    """The file's name, for messages (``sweep.csv``)."""
    columns: tuple[str, ...]
    strings: frozenset[str] = frozenset()
    bools: frozenset[str] = frozenset()
    ints: frozenset[str] = frozenset()

    @staticmethod
    def format(value) -> str:
        """One cell: '' for None, true/false, shortest round-trip floats, text on one line."""
        if value is None:
            return ""
        if isinstance(value, (bool, np.bool_)):
            return "true" if value else "false"
        if isinstance(value, (float, np.floating)):
            return repr(float(value))
        if isinstance(value, np.integer):
            return str(int(value))
        return " ".join(str(value).split())

    def parse(self, column: str, text: str):
        """The typed value of ``column``'s cell ``text``; ValueError naming the column if malformed."""
        if text == "":
            return None
        if column in self.strings:
            return text
        if column in self.bools:
            if text not in ("true", "false"):
                raise ValueError(f"{column}: expected true/false, got {text!r}")
            return text == "true"
        try:
            return int(text) if column in self.ints else float(text)
        except ValueError:
            kind = "an integer" if column in self.ints else "a number"
            raise ValueError(f"{column}: expected {kind}, got {text!r}") from None

    def cells(self, row: dict) -> list[str]:
        """``row``'s cells in column order (a missing column is empty)."""
        return [self.format(row.get(c)) for c in self.columns]

    def append(self, path: Path, row: dict) -> None:
        """Append ``row`` to ``path`` (the header first when the file is new or empty), flushed to disk."""
        with TableWriter(self, path) as writer:
            writer.write(row)

    def read(self, path: Path, *, repair: bool = False) -> list[dict]:
        """The typed rows of ``path``.

        A partial last line (a job killed mid-write) is dropped; ``repair=True`` also cuts it off the
        file (before appending to it). UserError naming the file (and line) for an unreadable file,
        another header, a row of the wrong length or a malformed cell.
        """
        try:
            raw = path.read_bytes()
        except OSError as e:
            raise UserError(f"{path}: cannot read: {e.strerror or e}") from None
        if raw and not raw.endswith(b"\n"):
            raw = raw[: raw.rfind(b"\n") + 1]
            if repair:
                with open(path, "r+b") as f:
                    f.truncate(len(raw))
        reader = csv.reader(raw.decode("utf-8", errors="replace").splitlines())
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != self.columns:
            raise UserError(f"{path}: not a {self.name} of this version (its header differs)")
        rows = []
        for line, values in enumerate(reader, start=2):
            if not values:
                continue
            if len(values) != len(self.columns):
                raise UserError(f"{path}: line {line}: expected {len(self.columns)} values, got {len(values)}")
            try:
                rows.append({c: self.parse(c, v) for c, v in zip(self.columns, values, strict=True)})
            except ValueError as e:
                raise UserError(f"{path}: line {line}: {e}") from None
        return rows


class TableWriter:
    """A :class:`CsvSchema` table open for appending, each row flushed and synced (a context manager)."""

    def __init__(self, schema: CsvSchema, path: Path):
        self.schema, self.path = schema, path
        new = not path.exists() or path.stat().st_size == 0
        self._file = open(path, "a", newline="", encoding="utf-8")  # noqa: SIM115 (closed by __exit__/close)
        self._writer = csv.writer(self._file)
        if new:
            self._writer.writerow(schema.columns)
            self._file.flush()

    def write(self, row: dict) -> None:
        self._writer.writerow(self.schema.cells(row))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
