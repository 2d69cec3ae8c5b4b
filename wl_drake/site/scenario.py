"""The site scenario: vehicle, loading and unloading poses, obstacles, planner settings.

A scenario file is YAML (JSON is valid YAML, so both load)::

    name: default
    vehicle: {L_f: 1.6, L_r: 1.6, v_max: 2.5, gdot_max: 0.25, gamma_max: 0.4}
    loading_pose: [0.0, 0.0, 0.0, 0.0]          # rear-axle state [x_r, y_r, theta, gamma]
    unloading_pose: [3.7, 6.5, 1.5707963267948966, 0.0]
    obstacles:
      - {name: pile, center: [6.3, 0.0], size: [4.0, 8.0], yaw: 0.0}
    safety_distance: 1.0
    outline_safety_distance: 0.5                # optional: the frames' distance (the machine's outline)
    planner: {N: 100, Ts: 0.2}
    ground: {slope_x: 0.05, slope_y: -0.02}     # optional; flat when left out
    truck_placement: {region: [1.5, 5.5, 11.0, 13.5], yaw_range: 0.5}   # optional: for operate

Optional fields: the vehicle's ``a_max``, ``gddot_max``, ``width``, ``rear_overhang``,
``front_overhang``, ``bucket_reach``, ``bucket_width`` (defaults from :class:`~wl_drake.model.VehicleParams`),
an obstacle's ``yaw`` (0) and ``bucket_may_enter`` (false), ``outline_safety_distance`` (0.5 m), the ``ground`` section (:class:`Ground`, flat),
the ``truck_placement`` section (:class:`TruckPlacement`, absent) and the ``work_cycle`` section
(:class:`~wl_drake.site.work.WorkSite`: the material and the truck's side height). Every other field is required.

A site loads through the project's one strict loader (:mod:`wl_drake.site.loader`): the
document is checked against these dataclasses' types, built with Drake's ``yaml_load_typed``
and validated by their ``validate()`` methods (ranges, unique obstacle names, poses within
the articulation limit and clear of the obstacles: the axle points by ``safety_distance``, the frames of
the machine's outline by ``outline_safety_distance``, the bucket outside every obstacle it may not enter).
Every problem raises
:class:`ScenarioError` with one line ``<file>: <field.path>: <problem>``.
"""

import dataclasses
import hashlib
import math
import os
import pathlib
import typing
from dataclasses import dataclass, field

from wl_drake import strict_json
from wl_drake.model import Rectangle, VehicleParams, checks
from wl_drake.site.loader import ConfigError, load_file, load_typed
from wl_drake.site.pose_checks import check_poses
from wl_drake.site.work import WorkSite

# No ``from __future__ import annotations`` here: yaml_load_typed reads the field types
# of the dataclasses below at run time and cannot resolve string annotations.

SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / "scenarios"
"""Directory of the scenario files shipped as package data."""

DEFAULT_SCENARIO = "default"
"""Name of the shipped scenario used when none is given."""

_SCENARIO_SUFFIXES = (".json", ".yaml", ".yml")


class ScenarioError(ConfigError):
    """An invalid or unreadable site file; one line naming the field (see :class:`ConfigError`)."""


DEFAULT_OUTLINE_SAFETY_DISTANCE = 0.5
"""A site's ``outline_safety_distance`` when its file gives none (m)."""

MAX_MAGNITUDE = 1e6
"""Largest |number| in a site document: positions and sizes (m), angles (rad), speeds (m/s)."""
MAX_STEPS = 100_000
"""Largest planner.N: steps per half (the planner's problem grows linearly with it)."""
MIN_POSITIVE = checks.MIN_POSITIVE
MAX_SLOPE = 0.3
"""Largest |ground.slope_x|, |ground.slope_y| (-): a loader site is not steeper than ~17 deg."""


def _required(**kw):
    return field(metadata={"required": True, **kw.pop("metadata", {})}, **kw)


@dataclass
class Obstacle:
    """An oriented rectangular obstacle on the site (pile, truck, rock, ...)."""

    name: str = _required(default="")
    """Unique name within the scenario."""
    center: list[float] = _required(default_factory=lambda: [0.0, 0.0], metadata={"length": 2})
    """Centre [x, y] (m)."""
    size: list[float] = _required(default_factory=lambda: [1.0, 1.0], metadata={"length": 2})
    """[length along yaw, width across it] (m)."""
    yaw: float = 0.0
    """Orientation of the length axis from the x axis (rad)."""
    bucket_may_enter: bool = False
    """The bucket (never the frames) may reach into this obstacle: the pile at loading, the truck's bed
    at unloading (:mod:`wl_drake.model.outline`)."""

    def validate(self) -> None:
        _nonempty(self, "name")
        checks.positive_entries(self, "size")

    def rectangle(self) -> Rectangle:
        """The obstacle as a :class:`~wl_drake.geometry.Rectangle`."""
        return Rectangle(
            center=(float(self.center[0]), float(self.center[1])),
            size=(float(self.size[0]), float(self.size[1])),
            yaw=float(self.yaw),
            name=self.name,
            bucket_may_enter=bool(self.bucket_may_enter),
        )


@dataclass
class PlannerConfig:
    """Discretisation of each half of the loading cycle (eq. 3)."""

    N: int = _required(default=100)
    """Steps per half (pile -> truck, truck -> pile)."""
    Ts: float = _required(default=0.2)
    """Sampling time (s); one half lasts ``N Ts``."""

    def validate(self) -> None:
        checks.integer_in(self, "N", 1, MAX_STEPS)
        checks.positive(self, "Ts")


@dataclass
class Ground:
    """The site's ground: a plane of constant gradient, flat by default.

    Height h(x, y) = slope_x x + slope_y y (m) over the site's world frame (the x, y of the site
    file). The high-fidelity and the multibody plants read it (their docs give the equations);
    the planner and the trackers do not: for them the site stays a map of obstacles.
    """

    slope_x: float = 0.0
    """dh/dx, rise over run along the site's x axis (-): 0.05 is a 5 % grade rising towards +x."""
    slope_y: float = 0.0
    """dh/dy, rise over run along the site's y axis (-)."""

    def validate(self) -> None:
        for name in ("slope_x", "slope_y"):
            checks.in_range(self, name, -MAX_SLOPE, MAX_SLOPE)

    def gradient(self) -> tuple[float, float]:
        """(slope_x, slope_y) as floats: the ``site_slope`` argument of the plant factories."""
        return float(self.slope_x), float(self.slope_y)

    def is_flat(self) -> bool:
        """Both slopes zero."""
        return self.slope_x == 0.0 and self.slope_y == 0.0


@dataclass
class TruckPlacement:
    """Where a working shift (``wl-drake operate``) may place the truck, the obstacle named ``truck``:
    optional, absent (empty region) by default. :mod:`wl_drake.site.truck` draws the poses."""

    region: list[float] = field(default_factory=list)
    """[x0, x1, y0, y1] (m): the box the truck's centre is drawn in (uniformly); empty: not given."""
    yaw_range: float = 0.0
    """Half-width of the uniform draw of the truck's yaw about its yaw in the site file (rad)."""

    def validate(self) -> None:
        if self.region:
            if len(self.region) != 4:
                raise ValueError(f"region: expected 4 numbers [x0, x1, y0, y1], got {len(self.region)}")
            x0, x1, y0, y1 = self.region
            if not (x0 < x1 and y0 < y1):
                raise ValueError(f"region: must be [x0, x1, y0, y1] with x0 < x1 and y0 < y1, got {list(self.region)}")
        checks.in_range(self, "yaw_range", 0.0, math.pi)

    def given(self) -> bool:
        """Whether the site file gives a region."""
        return bool(self.region)


@dataclass
class Scenario:
    """A loading site. The defaults exist only so that ``yaml_load_typed`` can construct
    the dataclass; files must spell out every required field (see the module docstring).
    """

    name: str = _required(default="")
    """Name of the site, recorded in plans and results."""
    vehicle: VehicleParams = _required(default_factory=VehicleParams)
    """Geometry and limits of the machine."""
    loading_pose: list[float] = _required(default_factory=lambda: [0.0, 0.0, 0.0, 0.0], metadata={"length": 4})
    """Rear-axle state at the pile [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    unloading_pose: list[float] = _required(default_factory=lambda: [0.0, 0.0, 0.0, 0.0], metadata={"length": 4})
    """Rear-axle state at the truck [x_r (m), y_r (m), theta (rad), gamma (rad)]."""
    obstacles: list[Obstacle] = _required(default_factory=list, metadata={"item": "obstacle"})
    """Rectangles the rear axle, joint and front axle keep ``safety_distance`` from."""
    safety_distance: float = _required(default=1.0)
    """Smallest allowed signed distance of the axle points to any obstacle (m): the paper's point model (eq. 4)."""
    outline_safety_distance: float = DEFAULT_OUTLINE_SAFETY_DISTANCE
    """What the planner keeps every frame from every obstacle, and the bucket from the obstacles it may
    not enter, at its interior knots and between them (m; optional). The loading and unloading poses keep
    it from every frame (:mod:`wl_drake.site.pose_checks`)."""
    planner: PlannerConfig = _required(default_factory=PlannerConfig)
    """Discretisation of each half."""
    ground: Ground = field(default_factory=Ground)
    """Constant terrain gradient; optional, flat when the file has no ``ground`` section."""
    truck_placement: TruckPlacement = field(default_factory=TruckPlacement)
    """Where ``operate`` may place the truck; optional (:class:`TruckPlacement`)."""
    work_cycle: WorkSite = field(default_factory=WorkSite)
    """The pile's material and the truck's side height (the cycle's phases); optional (:class:`~wl_drake.site.work.WorkSite`)."""

    def validate(self) -> None:
        """Cross-field checks (the fields' own ranges are their classes' ``validate()``)."""
        _nonempty(self, "name")
        first_index: dict[str, int] = {}
        for i, obstacle in enumerate(self.obstacles):
            if obstacle.name in first_index:
                raise ValueError(
                    f"obstacles[{i}].name: duplicate obstacle name {obstacle.name!r} "
                    f"(also obstacles[{first_index[obstacle.name]}])"
                )
            first_index[obstacle.name] = i
        checks.positive(self, "safety_distance", "outline_safety_distance")
        if self.truck_placement.given() and "truck" not in first_index:
            raise ValueError("truck_placement: the site has no obstacle named 'truck' to place")
        check_poses(self)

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
        as their shortest round-trip repr, so equal content always gives equal text. A flat
        ``ground`` and the default ``outline_safety_distance`` are left out, so that sites (and the plans
        made for them) keep the hash they had before the fields existed. The ``work_cycle`` and
        ``truck_placement`` sections are left out always: they set a shift's phases (the fill, the dump
        height) and where it draws its trucks, and no plan or run depends on them, so a site's plans and
        runs match it whatever its material and placement region (the shipped sites gained theirs on
        2026-12-24); a shift's identity (:meth:`~wl_drake.sim.shift.ShiftJob.identity`) holds the work
        section and the trucks drawn.
        """
        content = self.to_dict()
        del content["work_cycle"], content["truck_placement"]
        if content["ground"] == _plain(Ground()):
            del content["ground"]
        if content["outline_safety_distance"] == DEFAULT_OUTLINE_SAFETY_DISTANCE:
            del content["outline_safety_distance"]
        text = strict_json.dumps(content, sort_keys=True, separators=(",", ":"))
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
    return {p.stem: p for p in sorted(SCENARIO_DIR.iterdir()) if p.is_file() and p.suffix in _SCENARIO_SUFFIXES}


# ---------------------------------------------------------------------------
# Public loading functions
# ---------------------------------------------------------------------------


def _nonempty(obj, name: str) -> None:
    if not getattr(obj, name).strip():
        raise ValueError(f"{name}: must not be empty")


def _as_scenario_error(e: ConfigError) -> ScenarioError:
    return ScenarioError(e.source, e.path, e.problem)


def scenario_from_dict(data: dict, *, source: str = "<dict>") -> Scenario:
    """Check, build and validate a parsed document (the same checks as files)."""
    try:
        return load_typed(Scenario, data, source=source, max_magnitude=MAX_MAGNITUDE)
    except ConfigError as e:
        raise _as_scenario_error(e) from None


def load_scenario(path: str | os.PathLike | None = None) -> Scenario:
    """Load and validate a site file (YAML or JSON), or a shipped site by name; ``None``: the default."""
    given, path = path, resolve_scenario(path)
    if not path.exists() and not path.suffix and len(path.parts) == 1:  # a name, not a path: which are there
        names = ", ".join(sorted(shipped_scenarios()))
        raise ScenarioError(str(given), "", f"not a scenario file, nor a shipped site ({names})")
    try:
        return load_file(Scenario, path, max_magnitude=MAX_MAGNITUDE, what="scenario file")
    except ConfigError as e:
        raise _as_scenario_error(e) from None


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
    """A short multi-line summary: name, hash, vehicle, poses, obstacles, planner, ground (if not flat)."""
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
    lines.append(
        f"safety distance: {scenario.safety_distance:g} m (axle points), "
        f"{scenario.outline_safety_distance:g} m (the outline's frames)"
    )
    N, Ts = scenario.planner.N, scenario.planner.Ts
    lines.append(f"planner:         N {N}, Ts {Ts:g} s ({N * Ts:g} s per half)")
    g = scenario.ground
    if not g.is_flat():
        steepest = math.hypot(g.slope_x, g.slope_y)
        lines.append(
            f"ground:          slope_x {100 * g.slope_x:g} %, slope_y {100 * g.slope_y:g} % "
            f"(steepest {100 * steepest:.3g} %, {math.degrees(math.atan(steepest)):.2f} deg)"
        )
    tp = scenario.truck_placement
    if tp.given():
        x0, x1, y0, y1 = tp.region
        lines.append(
            f"truck placement: centre in x [{x0:g}, {x1:g}] m, y [{y0:g}, {y1:g}] m, yaw +-{tp.yaw_range:g} rad "
            f"(wl-drake operate)"
        )
    w, fill = scenario.work_cycle, scenario.work_cycle.fill_model()
    lines.append(
        f"work cycle:      {w.material} (fill factor {fill.fill_factor[0]:g}-{fill.fill_factor[1]:g}, fill "
        f"{fill.fill_time_s[0]:g}-{fill.fill_time_s[1]:g} s, {fill.loose_density_t_m3:g} t/m^3), truck side "
        f"{w.truck_side_height:g} m"
    )
    return "\n".join(lines)
