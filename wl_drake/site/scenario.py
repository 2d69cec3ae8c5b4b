"""The site scenario: vehicle, loading and unloading poses, obstacles, planner settings.

A scenario file is YAML (JSON is valid YAML, so both load)::

    name: default
    vehicle: {L_f: 1.6, L_r: 1.6, v_max: 2.5, gdot_max: 0.25, gamma_max: 0.4}
    loading_pose: [0.0, 0.0, 0.0, 0.0]          # rear-axle state [x_r, y_r, theta, gamma]
    unloading_pose: [3.7, 6.5, 1.5707963267948966, 0.0]
    obstacles:
      - {name: pile, center: [6.3, 0.0], size: [4.0, 8.0], yaw: 0.0}
    safety_distance: 1.0
    planner: {N: 100, Ts: 0.2}

Optional fields: the vehicle's ``a_max``, ``gddot_max``, ``width``, ``rear_overhang``,
``front_overhang`` (defaults from :class:`~wl_drake.model.VehicleParams`) and an
obstacle's ``yaw`` (0). Every other field is required.

Loading is two steps. The raw document is validated first (:func:`scenario_from_dict`),
because Drake's ``yaml_load_typed`` on its own fills missing fields from dataclass
defaults, turns strings such as ``"nan"`` into numbers and names only the leaf field in
its errors. Only then does ``yaml_load_typed`` build the typed dataclasses. Every
problem raises :class:`ScenarioError` with one line ``<file>: <field.path>: <problem>``.
"""

import dataclasses
import difflib
import hashlib
import json
import math
import os
import pathlib
import re
import typing
from dataclasses import dataclass, field

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from wl_drake.errors import UserError
from wl_drake.model import Rectangle, VehicleParams, axle_points, signed_distance

# No ``from __future__ import annotations`` here: yaml_load_typed reads the field types
# of the dataclasses below at run time and cannot resolve string annotations.

SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / "scenarios"
"""Directory of the scenario files shipped as package data."""

DEFAULT_SCENARIO = "default"
"""Name of the shipped scenario used when none is given."""

_SCENARIO_SUFFIXES = (".json", ".yaml", ".yml")


class ScenarioError(UserError, ValueError):
    """An invalid or unreadable scenario; the message is one line naming the field.

    A :class:`~wl_drake.errors.UserError` (the CLI prints it and exits with code 2) and
    a ``ValueError`` (it is bad input to a function).
    """

    def __init__(self, source: str, path: str = "", problem: str | None = None):
        # ScenarioError("whole message") also works, for callers that compose their own.
        if problem is None:
            source, path, problem = "", "", source
        self.source = source
        """File (or ``<dict>``) the scenario came from."""
        self.path = path
        """Dotted field path such as ``obstacles[1].size[0]``; empty for file-level problems."""
        self.problem = problem
        """What is wrong, without the file and path."""
        parts = [p for p in (source, path, problem) if p]
        # One line always: YAML parser messages span several lines.
        super().__init__(" ".join(": ".join(parts).split()))


@dataclass
class Obstacle:
    """An oriented rectangular obstacle on the site (pile, truck, rock, ...)."""

    name: str = ""
    """Unique name within the scenario."""
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """Centre [x, y] (m)."""
    size: list[float] = field(default_factory=lambda: [1.0, 1.0])
    """[length along yaw, width across it] (m)."""
    yaw: float = 0.0
    """Orientation of the length axis from the x axis (rad)."""

    def rectangle(self) -> Rectangle:
        """The obstacle as a :class:`~wl_drake.geometry.Rectangle`."""
        return Rectangle(
            center=(float(self.center[0]), float(self.center[1])),
            size=(float(self.size[0]), float(self.size[1])),
            yaw=float(self.yaw),
            name=self.name,
        )


@dataclass
class PlannerConfig:
    """Discretisation of each half of the loading cycle (eq. 3)."""

    N: int = 100
    """Steps per half (pile -> truck, truck -> pile)."""
    Ts: float = 0.2
    """Sampling time (s); one half lasts ``N Ts``."""


@dataclass
class Scenario:
    """A loading site. The defaults exist only so that ``yaml_load_typed`` can construct
    the dataclass; files must spell out every required field (see the module docstring).
    """

    name: str = ""
    """Name of the site, recorded in plans and results."""
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    """Geometry and limits of the machine."""
    loading_pose: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    """Rear-axle state at the pile [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    unloading_pose: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    """Rear-axle state at the truck [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    obstacles: list[Obstacle] = field(default_factory=list)
    """Rectangles the rear axle, joint and front axle keep ``safety_distance`` from."""
    safety_distance: float = 1.0
    """Smallest allowed signed distance of the axle points to any obstacle (m)."""
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    """Discretisation of each half."""

    def rectangles(self) -> list[Rectangle]:
        """The obstacles as rectangles, in file order."""
        return [o.rectangle() for o in self.obstacles]

    def to_dict(self) -> dict:
        """Plain data with every field spelled out and each value of its field's type; loads back."""
        return _plain(self)

    def sha256(self) -> str:
        """Hash of the content, independent of file format, key order and spelled-out defaults.

        The canonical form is the sorted-key compact JSON of :meth:`to_dict`. Values there
        have their field's type (``1`` in a float field is ``1.0``) and Python writes floats
        as their shortest round-trip repr, so equal content always gives equal text.
        """
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(obj) -> dict:
    """Dataclass -> dict, converting every value to its annotated type."""
    hints = typing.get_type_hints(type(obj))
    return {f.name: _coerce(getattr(obj, f.name), hints[f.name]) for f in dataclasses.fields(obj)}


def _coerce(value, hint):
    if hint is float:
        return float(value) + 0.0  # -0.0 + 0.0 == +0.0, so a sign of zero does not change the hash
    if hint is int:
        return int(value)
    if typing.get_origin(hint) is list:
        (item_hint,) = typing.get_args(hint)
        return [_coerce(v, item_hint) for v in value]
    if dataclasses.is_dataclass(hint):
        return _plain(value)
    return value


# ---------------------------------------------------------------------------
# Locating scenario files
# ---------------------------------------------------------------------------


def default_scenario_path() -> pathlib.Path:
    """Path of the shipped default scenario."""
    return SCENARIO_DIR / f"{DEFAULT_SCENARIO}.json"


def shipped_scenarios() -> dict[str, pathlib.Path]:
    """Name (file stem) -> path of every scenario file shipped in ``wl_drake/scenarios``."""
    return {
        p.stem: p
        for p in sorted(SCENARIO_DIR.iterdir())
        if p.is_file() and p.suffix in _SCENARIO_SUFFIXES
    }


# ---------------------------------------------------------------------------
# Parsing: YAML with duplicate-key detection and YAML 1.2 / JSON exponent floats
# ---------------------------------------------------------------------------


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that also reads JSON floats such as ``1e3`` and ``2.5E-1`` as floats.

    PyYAML implements YAML 1.1, whose float pattern needs a dot and a signed exponent,
    so it would read those valid JSON numbers as strings.
    """


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _child_path(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _check_duplicate_keys(node: yaml.Node, path: str, source: str) -> None:
    """Raise on a repeated mapping key; plain PyYAML silently keeps the last one."""
    if isinstance(node, yaml.MappingNode):
        seen: dict = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            child = _child_path(path, key)
            if key is not None and key in seen:
                raise ScenarioError(
                    source,
                    child,
                    f"duplicate key (line {seen[key] + 1} and line {key_node.start_mark.line + 1})",
                )
            if key is not None:
                seen[key] = key_node.start_mark.line
            _check_duplicate_keys(value_node, child, source)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_duplicate_keys(item, _child_path(path, i), source)


def _parse_yaml(text: str, source: str):
    """Parse one YAML/JSON document into plain data (dict, list, str, int, float, ...)."""
    try:
        # The loader reads the text when it is created: characters YAML forbids raise here.
        loader = _StrictLoader(text)
    except yaml.YAMLError as e:
        raise ScenarioError(source, "", f"not valid YAML or JSON ({getattr(e, 'reason', None) or e})") from None
    try:
        node = loader.get_single_node()
        if node is None:
            raise ScenarioError(source, "", "empty file; expected a scenario mapping")
        _check_duplicate_keys(node, "", source)
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(e, "problem", None) or str(e)
        raise ScenarioError(source, "", f"not valid YAML or JSON ({what}{where})") from None
    finally:
        loader.dispose()


# ---------------------------------------------------------------------------
# Validation of the raw document
# ---------------------------------------------------------------------------

MAX_MAGNITUDE = 1e6
"""Largest |number| in a scenario document: positions and sizes (m), angles (rad), speeds (m/s)."""
MIN_POSITIVE = 1e-6
"""Smallest value of a quantity that must be positive (its units: m, s, rad, m/s)."""
MAX_STEPS = 100_000
"""Largest planner.N: steps per half (the planner's problem grows linearly with it)."""

_TOP_REQUIRED = (
    "name",
    "vehicle",
    "loading_pose",
    "unloading_pose",
    "obstacles",
    "safety_distance",
    "planner",
)

# Every VehicleParams field must appear here (a test checks it): required or optional,
# and the smallest allowed value (strict bound or not). gamma_max also has an upper bound.
_VEHICLE_RULES: dict[str, tuple[bool, str]] = {
    "L_f": (True, ">0"),
    "L_r": (True, ">0"),
    "v_max": (True, ">0"),
    "gdot_max": (True, ">0"),
    "gamma_max": (True, ">0"),
    "a_max": (False, ">0"),
    "gddot_max": (False, ">0"),
    "width": (False, ">0"),
    "rear_overhang": (False, ">=0"),
    "front_overhang": (False, ">=0"),
}

_OBSTACLE_REQUIRED = ("name", "center", "size")
_OBSTACLE_OPTIONAL = ("yaw",)
_PLANNER_REQUIRED = ("N", "Ts")

_POSE_NAMES = ("x_r", "y_r", "theta", "gamma")


def _describe(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, (int, float)):
        return f"{type(value).__name__} {value!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


class _Validator:
    """Checks a parsed document; the first problem raises :class:`ScenarioError`."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, problem: str) -> typing.NoReturn:
        raise ScenarioError(self.source, path, problem)

    def mapping(self, value, path: str, required, optional=()) -> dict:
        if not isinstance(value, dict):
            self.fail(path or "top level", f"expected a mapping, got {_describe(value)}")
        allowed = list(required) + list(optional)
        for key in value:
            if not isinstance(key, str):
                self.fail(_child_path(path, key), f"field names must be strings, got {_describe(key)}")
            if key not in allowed:
                # A wrong case (L_F) is the likeliest typo; difflib alone would suggest L_r.
                hint = [a for a in allowed if a.lower() == key.lower()] or difflib.get_close_matches(key, allowed, n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(allowed)}"
                self.fail(_child_path(path, key), f"unknown field{extra}")
        for key in required:
            if key not in value:
                self.fail(_child_path(path, key), "missing required field")
        return value

    def number(self, value, path: str, *, lower: str | None = None, upper: float | None = None) -> float:
        # bool is an int subclass in Python but never a number in a scenario; strings such
        # as "1.0" or "nan" are rejected too (yaml_load_typed would silently convert them).
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"expected a number, got {_describe(value)}")
        try:
            x = float(value)
        except OverflowError:  # an int beyond the float range (about 1.8e308)
            x = math.inf
        if not math.isfinite(x):
            shown = f"{value!r}" if len(repr(value)) <= 24 else f"an integer of {len(str(abs(value)))} digits"
            self.fail(path, f"expected a finite number, got {shown}")
        if abs(x) > MAX_MAGNITUDE:
            # Finite but absurd (1e308 m): the geometry would overflow in numpy and no site is this big.
            self.fail(path, f"must be within +-{MAX_MAGNITUDE:g} (lengths in m, angles in rad, speeds in m/s), "
                            f"got {value!r}")
        if lower == ">0" and not x > 0.0:
            self.fail(path, f"must be > 0, got {value!r}")
        if lower == ">0" and x < MIN_POSITIVE:
            # Positive but vanishing (a subnormal): divisions by it overflow downstream.
            self.fail(path, f"must be >= {MIN_POSITIVE:g}, got {value!r}")
        if lower == ">=0" and not x >= 0.0:
            self.fail(path, f"must be >= 0, got {value!r}")
        if upper is not None and not x < upper:
            self.fail(path, f"must be < {upper:.6g}, got {value!r}")
        return x

    def integer(self, value, path: str, *, positive: bool, upper: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {_describe(value)}")
        if positive and value <= 0:
            self.fail(path, f"must be > 0, got {value!r}")
        if upper is not None and value > upper:
            shown = f"{value!r}" if len(repr(value)) <= 24 else f"an integer of {len(str(abs(value)))} digits"
            self.fail(path, f"must be <= {upper}, got {shown}")
        return value

    def string(self, value, path: str) -> str:
        if not isinstance(value, str):
            self.fail(path, f"expected a string, got {_describe(value)}")
        if not value.strip():
            self.fail(path, "must not be empty")
        return value

    def vector(self, value, path: str, length: int, *, lower: str | None = None) -> list[float]:
        if not isinstance(value, list):
            self.fail(path, f"expected a list of {length} numbers, got {_describe(value)}")
        if len(value) != length:
            self.fail(path, f"expected {length} numbers, got {len(value)}")
        return [self.number(v, _child_path(path, i), lower=lower) for i, v in enumerate(value)]

    def document(self, data) -> None:
        top = self.mapping(data, "", _TOP_REQUIRED)
        self.string(top["name"], "name")

        vehicle = self.mapping(
            top["vehicle"],
            "vehicle",
            [k for k, (req, _) in _VEHICLE_RULES.items() if req],
            [k for k, (req, _) in _VEHICLE_RULES.items() if not req],
        )
        for key, (_, lower) in _VEHICLE_RULES.items():
            if key in vehicle:
                # |gamma| reaching pi/2 folds the machine; eq. (1) is singular near there.
                upper = math.pi / 2 if key == "gamma_max" else None
                self.number(vehicle[key], f"vehicle.{key}", lower=lower, upper=upper)

        for pose in ("loading_pose", "unloading_pose"):
            self.vector(top[pose], pose, 4)

        obstacles = top["obstacles"]
        if not isinstance(obstacles, list):
            self.fail("obstacles", f"expected a list of obstacles, got {_describe(obstacles)}")
        first_index: dict[str, int] = {}
        for i, obstacle in enumerate(obstacles):
            path = f"obstacles[{i}]"
            self.mapping(obstacle, path, _OBSTACLE_REQUIRED, _OBSTACLE_OPTIONAL)
            name = self.string(obstacle["name"], f"{path}.name")
            if name in first_index:
                self.fail(f"{path}.name", f"duplicate obstacle name {name!r} (also obstacles[{first_index[name]}])")
            first_index[name] = i
            self.vector(obstacle["center"], f"{path}.center", 2)
            self.vector(obstacle["size"], f"{path}.size", 2, lower=">0")
            if "yaw" in obstacle:
                self.number(obstacle["yaw"], f"{path}.yaw")

        self.number(top["safety_distance"], "safety_distance", lower=">0")

        planner = self.mapping(top["planner"], "planner", _PLANNER_REQUIRED)
        self.integer(planner["N"], "planner.N", positive=True, upper=MAX_STEPS)
        self.number(planner["Ts"], "planner.Ts", lower=">0")

    def poses(self, scenario: Scenario) -> None:
        """Cross-field checks on the built scenario: articulation limit and clearances."""
        p = scenario.vehicle
        rects = scenario.rectangles()
        for pose_name in ("loading_pose", "unloading_pose"):
            pose = np.asarray(getattr(scenario, pose_name), dtype=float)
            gamma = pose[3]
            if abs(gamma) > p.gamma_max:
                self.fail(
                    f"{pose_name}[3]",
                    f"|gamma| = {abs(gamma):.4g} rad exceeds vehicle.gamma_max = {p.gamma_max:.4g} rad",
                )
            for point_name, point in zip(("rear axle", "joint", "front axle"), axle_points(pose, p)):
                for obstacle, rect in zip(scenario.obstacles, rects):
                    d = float(signed_distance(point, rect))
                    if d < scenario.safety_distance:
                        where = "inside" if d < 0 else f"{d:.3f} m from"
                        self.fail(
                            pose_name,
                            f"{point_name} at ({point[0]:.3f}, {point[1]:.3f}) is {where} obstacle "
                            f"'{obstacle.name}' (signed distance {d:.3f} m < safety_distance "
                            f"{scenario.safety_distance:.3f} m)",
                        )


# ---------------------------------------------------------------------------
# Building the typed dataclasses with yaml_load_typed
# ---------------------------------------------------------------------------


def _resolved_schema(cls: type) -> type:
    """A copy of dataclass ``cls`` whose field types are real types, not strings.

    :mod:`wl_drake.model.kinematics` uses ``from __future__ import annotations``, so the field
    types of VehicleParams are strings that yaml_load_typed cannot interpret.
    """
    hints = typing.get_type_hints(cls)
    fields = []
    for f in dataclasses.fields(cls):
        default = (
            field(default=f.default)
            if f.default is not dataclasses.MISSING
            else field(default_factory=f.default_factory)
        )
        fields.append((f.name, hints[f.name], default))
    return dataclasses.make_dataclass(cls.__name__, fields)


_VEHICLE_SCHEMA = _resolved_schema(VehicleParams)


def _build(data: dict, source: str) -> Scenario:
    """Typed dataclasses from an already validated document."""
    # The validated document has only finite numbers, so JSON text (valid YAML) carries
    # it to yaml_load_typed exactly. Missing optional fields take the dataclass defaults,
    # which is what the format specifies for them.
    rest = {k: v for k, v in data.items() if k != "vehicle"}
    try:
        scenario = yaml_load_typed(schema=Scenario, data=json.dumps(rest), allow_schema_with_no_yaml=True)
        vehicle = yaml_load_typed(schema=_VEHICLE_SCHEMA, data=json.dumps(data["vehicle"]))
    except (RuntimeError, ValueError, TypeError) as e:  # pragma: no cover - validation comes first
        raise ScenarioError(source, "", f"cannot build scenario ({e})") from None
    scenario.vehicle = VehicleParams(**dataclasses.asdict(vehicle))
    return scenario


# ---------------------------------------------------------------------------
# Public loading functions
# ---------------------------------------------------------------------------


def scenario_from_dict(data: dict, *, source: str = "<dict>") -> Scenario:
    """Validate a parsed document and build the :class:`Scenario` (same checks as files)."""
    validator = _Validator(source)
    validator.document(data)
    scenario = _build(data, source)
    validator.poses(scenario)
    return scenario


def load_scenario(path: str | os.PathLike | None = None) -> Scenario:
    """Load and validate a scenario file (YAML or JSON); ``None`` loads the shipped default."""
    path = default_scenario_path() if path is None else pathlib.Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(source, "", "scenario file not found") from None
    except IsADirectoryError:
        raise ScenarioError(source, "", "is a directory, not a scenario file") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(source, "", f"not a text file ({e.reason})") from None
    except OSError as e:
        raise ScenarioError(source, "", f"cannot read scenario file ({e.strerror or e})") from None
    data = _parse_yaml(text, source)
    return scenario_from_dict(data, source=source)


def resolve_scenario(name_or_path: str | os.PathLike | None) -> pathlib.Path:
    """Path of a scenario given as a file path or as the name of a shipped one.

    ``None`` is the shipped default. An existing file wins over a shipped name, so
    ``quarry`` means ``wl_drake/scenarios/quarry.yaml`` unless ``./quarry`` exists.
    """
    if name_or_path is None:
        return default_scenario_path()
    path = pathlib.Path(name_or_path)
    shipped = shipped_scenarios()
    if not path.exists() and str(name_or_path) in shipped:
        return shipped[str(name_or_path)]
    return path


def describe_scenario(scenario: Scenario) -> str:
    """A short multi-line summary: name, hash, vehicle, poses, obstacles, planner."""
    p = scenario.vehicle

    def pose(x) -> str:
        return (
            f"x_r {x[0]:.3f} m, y_r {x[1]:.3f} m, theta {x[2]:.4f} rad ({math.degrees(x[2]):.1f} deg), "
            f"gamma {x[3]:.4f} rad"
        )

    lines = [
        f"scenario:        {scenario.name}",
        f"sha256:          {scenario.sha256()}",
        f"vehicle:         L_f {p.L_f:g} m, L_r {p.L_r:g} m, v_max {p.v_max:g} m/s, "
        f"gdot_max {p.gdot_max:g} rad/s, gamma_max {p.gamma_max:g} rad "
        f"(min turning radius {p.min_turning_radius():.2f} m)",
        f"loading pose:    {pose(scenario.loading_pose)}",
        f"unloading pose:  {pose(scenario.unloading_pose)}",
        f"obstacles:       {len(scenario.obstacles)}",
    ]
    width = max((len(o.name) for o in scenario.obstacles), default=0)
    for o in scenario.obstacles:
        lines.append(
            f"  {o.name:<{width}}  center ({o.center[0]:.2f}, {o.center[1]:.2f}) m, "
            f"size {o.size[0]:.2f} x {o.size[1]:.2f} m, yaw {o.yaw:.4f} rad"
        )
    lines.append(f"safety distance: {scenario.safety_distance:g} m")
    N, Ts = scenario.planner.N, scenario.planner.Ts
    lines.append(f"planner:         N {N}, Ts {Ts:g} s ({N * Ts:g} s per half)")
    return "\n".join(lines)
