"""The one strict loader of typed configuration: sites, settings, plant parameters.

Every configuration of the project is a tree of dataclasses (the manipulation library's
``Scenario`` pattern). A document is loaded in three steps:

1. :func:`parse_document`: YAML (JSON is valid YAML) into plain data, a repeated mapping key
   being an error (PyYAML would keep the last one silently) and JSON's ``1e3`` a float;
2. :func:`check_document`: the data against the dataclass tree's type hints: unknown fields
   (with a did-you-mean, or the new place of a field in the class's ``MOVED_FIELDS``), required
   fields (``field(metadata={"required": True})``), numbers
   that are booleans or strings, non-finite or beyond ``max_magnitude``, list lengths
   (``metadata={"length": n}`` or a fixed ``tuple``). Drake's ``yaml_load_typed`` on its own
   would fill missing fields, read ``"nan"`` as a number and name only the leaf field;
3. Drake's ``yaml_load_typed`` builds the dataclasses (over ``defaults`` when given), and
   :func:`validate_tree` calls each dataclass's ``validate()`` once, children first.

A ``validate()`` method raises ``ValueError("<field path relative to its object>: <problem>")``;
the loader puts the object's own path in front. Every problem raises :class:`ConfigError`,
one line ``<source>: <field.path>: <problem>``. The dataclasses must carry real annotations
(no ``from __future__ import annotations``) and lists rather than tuples, as
``yaml_load_typed`` reads them at run time.
"""

import copy
import dataclasses
import difflib
import math
import os
import pathlib
import re
import types
import typing

import yaml
from pydrake.common.yaml import yaml_load_typed

from wl_drake import strict_json
from wl_drake.errors import UserError


class ConfigError(UserError, ValueError):
    """An invalid or unreadable configuration; the message is one line naming the field.

    A :class:`~wl_drake.errors.UserError` (the CLI prints it and exits with code 2) and a
    ``ValueError`` (it is bad input to a function).
    """

    def __init__(self, source: str, path: str = "", problem: str | None = None):
        # ConfigError("whole message") also works, for callers that compose their own.
        if problem is None:
            source, path, problem = "", "", source
        self.source = source
        """File (or ``<dict>``) the configuration came from."""
        self.path = path
        """Dotted field path such as ``obstacles[1].size[0]``; empty for file-level problems."""
        self.problem = problem
        """What is wrong, without the file and path."""
        parts = [p for p in (source, path, problem) if p]
        # One line always: YAML parser messages span several lines.
        super().__init__(" ".join(": ".join(parts).split()))


# ---------------------------------------------------------------------------
# 1. Parsing: YAML with duplicate-key detection and YAML 1.2 / JSON exponent floats
# ---------------------------------------------------------------------------


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that also reads JSON floats such as ``1e3`` and ``2.5E-1`` as floats, and the bare
    ``NaN`` / ``Infinity`` that Python's json writes as the non-finite floats they mean.

    PyYAML implements YAML 1.1, whose float pattern needs a dot and a signed exponent,
    so it would read those valid JSON numbers as strings.
    """


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789")
)
# The bare NaN and Infinity of Python's json (not JSON, and YAML 1.1 reads them as strings) as the numbers
# they mean, so that a file carrying one is told it is not finite rather than that it is a string; quoted,
# they stay strings.
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(r"^(?:NaN|[-+]?Infinity)$"), list("NI-+"))


def child_path(path: str, key) -> str:
    """``path`` extended by a mapping key or a list index."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _check_duplicate_keys(node: yaml.Node, path: str, source: str) -> None:
    if isinstance(node, yaml.MappingNode):
        seen: dict = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            child = child_path(path, key)
            if key is not None and key in seen:
                raise ConfigError(
                    source, child, f"duplicate key (line {seen[key] + 1} and line {key_node.start_mark.line + 1})"
                )
            if key is not None:
                seen[key] = key_node.start_mark.line
            _check_duplicate_keys(value_node, child, source)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_duplicate_keys(item, child_path(path, i), source)


def parse_document(text: str, source: str, *, empty=None):
    """One YAML/JSON document as plain data (dict, list, str, int, float, ...).

    ``empty``: what an empty document means (``None``: it is an error).
    """
    try:
        # The loader reads the text when it is created: characters YAML forbids raise here.
        loader = _StrictLoader(text)
    except yaml.YAMLError as e:
        raise ConfigError(source, "", f"not valid YAML or JSON ({getattr(e, 'reason', None) or e})") from None
    try:
        node = loader.get_single_node()
        if node is None:
            if empty is None:
                raise ConfigError(source, "", "empty file; expected a mapping")
            return empty
        _check_duplicate_keys(node, "", source)
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(e, "problem", None) or str(e)
        raise ConfigError(source, "", f"not valid YAML or JSON ({what}{where})") from None
    finally:
        loader.dispose()


def read_text(path: str | os.PathLike, what: str = "file") -> str:
    """The text of ``path``; an unreadable, missing or binary file is a :class:`ConfigError`."""
    path = pathlib.Path(path)
    source = str(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(source, "", f"{what} not found") from None
    except IsADirectoryError:
        raise ConfigError(source, "", f"is a directory, not a {what}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(source, "", f"not a text file ({e.reason})") from None
    except OSError as e:
        raise ConfigError(source, "", f"cannot read {what} ({e.strerror or e})") from None


# ---------------------------------------------------------------------------
# 2. The document against the dataclass tree's types
# ---------------------------------------------------------------------------


def describe(value) -> str:
    """A value as an error message shows it: its kind and, when short, itself."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, (int, float)):
        return f"{type(value).__name__} {_shown(value)}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def _shown(value) -> str:
    return f"{value!r}" if len(repr(value)) <= 24 else f"an integer of {len(str(abs(value)))} digits"


def _optional_inner(tp):
    """``X`` for ``X | None`` / ``Optional[X]``; None when ``tp`` is no optional."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0]
    return None


SETTINGS_MAX_MAGNITUDE = 1e12
"""Largest |number| in a settings or model file, in the field's own units. The largest shipped value
is the multibody servo's stiffness, 1e7 N m/rad; a number past 1e12 is a slip of units or a typo,
and the product of two such numbers (1e24) stays far from the float range (1.8e308)."""
SITE_UNITS = "lengths in m, angles in rad, speeds in m/s"
"""The units the magnitude message names for a site document."""


class _Checker:
    def __init__(self, source: str, max_magnitude: float | None, units: str = SITE_UNITS):
        self.source, self.max_magnitude, self.units = source, max_magnitude, units

    def fail(self, path: str, problem: str) -> typing.NoReturn:
        raise ConfigError(self.source, path, problem)

    def value(self, tp, value, path: str, length: int | None = None, what: str = "") -> None:
        inner = _optional_inner(tp)
        if inner is not None:
            if value is not None:
                self.value(inner, value, path, length, what)
            return
        if dataclasses.is_dataclass(tp):
            self.mapping(tp, value, path)
        elif tp is bool:
            if not isinstance(value, bool):
                self.fail(path, f"expected true or false, got {describe(value)}")
        elif tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                self.fail(path, f"expected an integer, got {describe(value)}")
        elif tp is float:
            self.number(value, path)
        elif tp is str:
            if not isinstance(value, str):
                self.fail(path, f"expected a string, got {describe(value)}")
        elif typing.get_origin(tp) in (list, tuple):
            self.sequence(tp, value, path, length, what)
        elif typing.get_origin(tp) is dict:
            if not isinstance(value, dict):
                self.fail(path, f"expected a mapping, got {describe(value)}")
            args = typing.get_args(tp)
            for key, item in value.items():
                if not isinstance(key, str):
                    self.fail(child_path(path, key), f"names must be strings, got {describe(key)}")
                if len(args) == 2 and args[1] is dict and not isinstance(item, dict):
                    self.fail(child_path(path, key), f"expected a mapping, got {describe(item)}")
        else:  # pragma: no cover - a schema type this loader does not know
            raise TypeError(f"{path}: unsupported field type {tp!r}")

    def number(self, value, path: str) -> None:
        # bool is an int subclass in Python but never a number here; strings such as "1.0"
        # or "nan" are rejected too (yaml_load_typed would silently convert them).
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"expected a number, got {describe(value)}")
        try:
            x = float(value)
        except OverflowError:  # an int beyond the float range (about 1.8e308)
            x = math.inf
        if not math.isfinite(x):
            self.fail(path, f"expected a finite number, got {_shown(value)}")
        if self.max_magnitude is not None and abs(x) > self.max_magnitude:
            # Finite but absurd (1e308 m): the geometry would overflow in numpy.
            units = f" ({self.units})" if self.units else ""
            self.fail(path, f"must be within +-{self.max_magnitude:g}{units}, got {_shown(value)}")

    def sequence(self, tp, value, path: str, length: int | None, what: str) -> None:
        args = typing.get_args(tp)
        fixed = typing.get_origin(tp) is tuple and args and args[-1] is not Ellipsis
        length = len(args) if fixed else length
        item_tp = args[0] if args else float
        noun = f"{what}s" if what else ("numbers" if item_tp in (float, int) else "items")
        if not isinstance(value, list):
            count = f"{length} " if length is not None else ""
            self.fail(path, f"expected a list of {count}{noun}, got {describe(value)}")
        if length is not None and len(value) != length:
            self.fail(path, f"expected {length} {noun}, got {len(value)}")
        for i, item in enumerate(value):
            self.value(args[i] if fixed else item_tp, item, child_path(path, i))

    def mapping(self, cls, value, path: str) -> None:
        if not isinstance(value, dict):
            self.fail(path or "top level", f"expected a mapping, got {describe(value)}")
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        allowed = list(fields)
        for key in value:
            if not isinstance(key, str):
                self.fail(child_path(path, key), f"field names must be strings, got {describe(key)}")
            if key not in fields:
                # A field that moved (a class's ``MOVED_FIELDS``: old name -> new path relative to it).
                moved = getattr(cls, "MOVED_FIELDS", {}).get(key)
                if moved:
                    self.fail(child_path(path, key), f"moved to {child_path(path, moved)}")
                # A wrong case (L_F) is the likeliest typo; difflib alone would suggest L_r.
                hint = [a for a in allowed if a.lower() == key.lower()] or difflib.get_close_matches(key, allowed, n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(allowed)}"
                self.fail(child_path(path, key), f"unknown field{extra}")
        for name, f in fields.items():
            if f.metadata.get("required") and name not in value:
                self.fail(child_path(path, name), "missing required field")
        hints = typing.get_type_hints(cls)
        for key, item in value.items():
            f = fields[key]
            self.value(hints[key], item, child_path(path, key), f.metadata.get("length"), f.metadata.get("item", ""))


def check_document(
    cls, data, *, source: str = "<dict>", max_magnitude: float | None = None, units: str = SITE_UNITS
) -> None:
    """Check plain ``data`` against dataclass ``cls``'s type tree; raise :class:`ConfigError`.

    ``max_magnitude``: the largest |number| (None: any finite one); ``units``: what the message
    says the numbers are in.
    """
    _Checker(source, max_magnitude, units).mapping(cls, data, "")


# ---------------------------------------------------------------------------
# 3. Building with yaml_load_typed and validating
# ---------------------------------------------------------------------------


def validate_tree(obj, path: str = "", *, source: str = "<dict>") -> None:
    """Call ``validate()`` of every dataclass in ``obj``'s tree once, children first.

    A ``ValueError("rel.path: problem")`` from ``validate()`` becomes a :class:`ConfigError`
    at ``path.rel.path``.
    """
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            if dataclasses.is_dataclass(item) and not isinstance(item, type):
                where = child_path(child_path(path, f.name), i) if isinstance(value, list) else child_path(path, f.name)
                validate_tree(item, where, source=source)
    check = getattr(obj, "validate", None)
    if check is None:
        return
    try:
        check()
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        rel, sep, problem = str(e).partition(": ")
        if not sep:
            rel, problem = "", str(e)
        raise ConfigError(source, ".".join(p for p in (path, rel) if p).replace(".[", "["), problem) from None


def load_typed(
    cls, data, *, source: str = "<dict>", defaults=None, max_magnitude: float | None = None, units: str = SITE_UNITS
):
    """A validated ``cls`` from plain ``data`` (fields it leaves out keep ``defaults``' values)."""
    check_document(cls, data, source=source, max_magnitude=max_magnitude, units=units)
    # Top-level fields marked ``metadata={"free": True}`` (a ``dict`` of plain data, such as the plugins'
    # own settings, checked later against the plugin's dataclass) are not Drake YAML schemas: they are
    # kept out of yaml_load_typed and set on the result as given.
    free = {f.name for f in dataclasses.fields(cls) if f.metadata.get("free")}
    typed = {k: v for k, v in data.items() if k not in free} if free and isinstance(data, dict) else data
    # The checked document holds only finite numbers, so JSON text (valid YAML) carries it
    # to yaml_load_typed exactly.
    try:
        obj = yaml_load_typed(
            schema=cls, data=strict_json.dumps(typed), defaults=defaults, allow_schema_with_no_yaml=True
        )
    except (RuntimeError, ValueError, TypeError) as e:  # pragma: no cover - the check comes first
        raise ConfigError(source, "", f"cannot build {cls.__name__} ({e})") from None
    for name in free & set(data if isinstance(data, dict) else ()):
        setattr(obj, name, copy.deepcopy(data[name]))
    validate_tree(obj, source=source)
    return obj


def load_file(
    cls,
    path: str | os.PathLike,
    *,
    defaults=None,
    max_magnitude: float | None = None,
    what: str = "file",
    empty=None,
    units: str = SITE_UNITS,
):
    """:func:`load_typed` of the YAML/JSON file ``path``; ``empty``: the data of an empty file."""
    source = str(path)
    data = parse_document(read_text(path, what), source, empty=empty)
    return load_typed(cls, data, source=source, defaults=defaults, max_magnitude=max_magnitude, units=units)
