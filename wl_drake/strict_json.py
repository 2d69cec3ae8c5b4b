"""Strict JSON: the one writer of every JSON document the commands write (RFC 8259, no NaN).

Python's ``json`` writes a non-finite float as the bare tokens ``NaN``, ``Infinity`` and
``-Infinity``, which are not JSON: strict parsers (JavaScript's ``JSON.parse``, ``jq``,
most other languages' libraries) refuse the whole file. :func:`dumps` writes them as ``null``
instead, and a document whose figures can be undefined says why beside them
(:func:`with_null_reasons`: a ``null_reasons`` object, figure name -> reason).

Besides floats, numpy scalars and arrays become plain numbers and lists, so a caller never
needs ``default=``. For finite data the text is exactly ``json.dumps``'s with the same
arguments, so the content hashes made from it (a site's sha256, a plan's digest) do not
change.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

NULL_REASONS_KEY = "null_reasons"
"""The key of the object that says why figures of a document are null."""


def finite_or_none(obj):
    """A copy of ``obj`` (dicts, lists, tuples, numbers, numpy values) with every non-finite
    float replaced by None and numpy values made plain Python ones."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite_or_none(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


def dumps(obj, **kwargs) -> str:
    """``json.dumps`` of :func:`finite_or_none` of ``obj``, with ``allow_nan=False`` (any other
    keyword as ``json.dumps`` takes it)."""
    return json.dumps(finite_or_none(obj), allow_nan=False, **kwargs)


def write_json(path, obj, *, indent: int = 1) -> Path:
    """Write ``obj`` as strict JSON to ``path`` (whole or not at all: a temporary name beside
    it, moved into place); returns the path."""
    path = Path(path)
    text = dumps(obj, indent=indent) + "\n"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _refuse_constant(name: str):
    raise ValueError(f"not strict JSON: {name}")


def loads(text: str):
    """Parse strict JSON: ``NaN``, ``Infinity`` and ``-Infinity`` are a ``ValueError``."""
    return json.loads(text, parse_constant=_refuse_constant)


def _undefined(value) -> bool:
    return value is None or (isinstance(value, (float, np.floating)) and not math.isfinite(float(value)))


def with_null_reasons(doc: dict, reasons: dict[str, str]) -> dict:
    """``doc`` with a ``null_reasons`` entry naming, for each key of ``reasons`` whose value in
    ``doc`` is undefined (None or non-finite), why; ``doc`` itself when none is."""
    why = {k: r for k, r in reasons.items() if k in doc and _undefined(doc[k])}
    return {**doc, NULL_REASONS_KEY: why} if why else doc


__all__ = ["NULL_REASONS_KEY", "dumps", "finite_or_none", "loads", "with_null_reasons", "write_json"]
