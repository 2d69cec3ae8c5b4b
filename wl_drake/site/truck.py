r"""The truck placed anew for each cycle of a working shift (issue 14).

The site's obstacle named ``truck`` and its unloading pose move together, rigidly: with the site
file's truck centre ``c0`` and yaw ``psi0`` and a new pose ``(c1, psi1)``, ``d = psi1 - psi0``, the
unloading pose ``[x, y, theta, gamma]`` becomes::

    [x', y'] = c1 + R(d) ([x, y] - c0),   theta' = theta + d,   gamma' = gamma

so the machine dumps from the same place relative to the truck bed. :func:`place_truck` returns the
site with the truck there, validated like a site file (a truck on the pile, or an unloading pose too
close to another obstacle, is refused with the reason); :func:`draw_truck_poses` draws seeded poses
from the site's ``truck_placement`` section (or a region and yaw range given to it);
:func:`load_truck_poses` reads one pose per cycle from a file.
"""

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from wl_drake.site.loader import ConfigError, load_file
from wl_drake.site.scenario import MAX_MAGNITUDE, Scenario, TruckPlacement

TRUCK = "truck"
"""The name of the obstacle that a shift places anew."""


@dataclass(frozen=True)
class TruckPose:
    """Where the truck stands: centre (m) and yaw (rad) of the ``truck`` obstacle."""

    x: float
    y: float
    yaw: float


def site_truck_pose(scenario: Scenario) -> TruckPose:
    """The truck's pose in the site file; ``ValueError`` when the site has no obstacle named ``truck``."""
    for o in scenario.obstacles:
        if o.name == TRUCK:
            return TruckPose(float(o.center[0]), float(o.center[1]), float(o.yaw))
    raise ValueError(f"site '{scenario.name}' has no obstacle named '{TRUCK}' to place")


def place_truck(scenario: Scenario, pose: TruckPose) -> Scenario:
    """The site with its truck at ``pose`` and the unloading pose moved with it (module docstring).

    Raises ``ValueError`` naming the problem when the placed site is not valid (the truck overlapping
    the unloading path's ends: an axle point of a pose within ``safety_distance`` of an obstacle).
    """
    old = site_truck_pose(scenario)
    d = pose.yaw - old.yaw
    c, s = math.cos(d), math.sin(d)
    x, y, theta, gamma = (float(a) for a in scenario.unloading_pose)
    rx, ry = x - old.x, y - old.y
    unloading = [pose.x + c * rx - s * ry, pose.y + s * rx + c * ry, theta + d, gamma]
    obstacles = [
        dataclasses.replace(o, center=[pose.x, pose.y], yaw=pose.yaw) if o.name == TRUCK else o
        for o in scenario.obstacles
    ]
    placed = dataclasses.replace(scenario, obstacles=obstacles, unloading_pose=unloading)
    placed.validate()
    return placed


def draw_truck_poses(scenario: Scenario, n: int, seed: int, placement: TruckPlacement | None = None) -> list[TruckPose]:
    """``n`` seeded truck poses: the centre uniform in ``placement.region``, the yaw uniform within
    +-``placement.yaw_range`` of the site's truck yaw. ``placement`` defaults to the site file's
    ``truck_placement`` section; ``ValueError`` when neither gives a region. Pose i does not depend
    on n (one row of draws per cycle)."""
    placement = placement or scenario.truck_placement
    placement.validate()
    if not placement.given():
        raise ValueError(
            f"site '{scenario.name}' has no truck_placement region: give one in the site file "
            f"or on the command line (--truck-region X0 X1 Y0 Y1)"
        )
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    base = site_truck_pose(scenario)
    x0, x1, y0, y1 = (float(a) for a in placement.region)
    u = np.random.default_rng([seed, 14]).random((n, 3))
    return [
        TruckPose(
            float(x0 + (x1 - x0) * a),
            float(y0 + (y1 - y0) * b),
            float(base.yaw + placement.yaw_range * (2.0 * c - 1.0)),
        )
        for a, b, c in u
    ]


def _required(default):
    return dataclasses.field(default=default, metadata={"required": True})


@dataclass
class _PoseRow:
    x: float = _required(0.0)
    """Centre x (m)."""
    y: float = _required(0.0)
    """Centre y (m)."""
    yaw: float = _required(0.0)
    """Yaw (rad)."""


@dataclass
class _PoseFile:
    poses: list[_PoseRow] = dataclasses.field(default_factory=list, metadata={"required": True, "item": "pose"})


def load_truck_poses(path: str | os.PathLike) -> list[TruckPose]:
    """One truck pose per cycle from a YAML/JSON file ``{poses: [{x: .., y: .., yaw: ..}, ...]}``,
    checked by the project's strict loader (:class:`~wl_drake.site.loader.ConfigError` names the field)."""
    # The site file's cap (+-1e6 m, rad): a pose beyond it overflows the planner's geometry.
    doc = load_file(_PoseFile, path, what="truck poses file", max_magnitude=MAX_MAGNITUDE)
    if not doc.poses:
        raise ConfigError(str(path), "poses", "expected at least one pose")
    return [TruckPose(float(r.x), float(r.y), float(r.yaw)) for r in doc.poses]
