"""Strict loading of nested settings dataclasses from YAML/JSON mappings.

Unknown keys, wrong types and non-finite numbers are errors naming the full field
path (``mpc.horizon``); missing keys keep the dataclass defaults (settings files
override only what they name).
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing
from pathlib import Path

import yaml

from wl_drake.errors import UserError


def _convert(tp, value, path: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return dataclass_from_mapping(tp, value, path)
    if origin is typing.Union or (origin is not None and str(origin) == "<class 'types.UnionType'>"):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, path)
    if tp is bool:
        if not isinstance(value, bool):
            raise UserError(f"{path}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{path}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise UserError(f"{path}: must be finite, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise UserError(f"{path}: expected a string, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise UserError(f"{path}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis and len(args) != len(value):
            raise UserError(f"{path}: expected {len(args)} values, got {len(value)}")
        item_types = args if origin is tuple and args and args[-1] is not Ellipsis else [args[0] if args else float] * len(value)
        out = [_convert(t, v, f"{path}[{i}]") for i, (t, v) in enumerate(zip(item_types, value))]
        return tuple(out) if origin is tuple else out
    return value


def dataclass_from_mapping(cls, data, path: str = ""):
    """Build ``cls`` from a mapping, overriding defaults with the keys given."""
    if not isinstance(data, dict):
        raise UserError(f"{path or '<top>'}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in names:
            where = f"{path}.{key}" if path else str(key)
            raise UserError(f"{where}: unknown field (known: {', '.join(sorted(names))})")
    kwargs = {k: _convert(hints[k], v, f"{path}.{k}" if path else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise UserError(f"{path or cls.__name__}: {e}") from None


def load_dataclass(cls, file: str | os.PathLike):
    """Load ``cls`` from a YAML/JSON file (missing keys keep their defaults)."""
    file = Path(file)
    try:
        text = file.read_text()
    except OSError as e:
        raise UserError(f"{file}: cannot read: {e.strerror or e}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise UserError(f"{file}: not YAML/JSON: {str(e).splitlines()[0]}") from None
    if data is None:
        data = {}
    try:
        return dataclass_from_mapping(cls, data)
    except UserError as e:
        raise UserError(f"{file}: {e}") from None
