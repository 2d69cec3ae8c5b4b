"""3D views of the loading cycle in Drake's Meshcat: a live system, replays, offline HTML.

Three ways in, sharing one drawing of the site and the machine:

- :class:`LoaderVisualizer` - a LeafSystem with one vector input ``state``
  ([x_r, y_r, theta, gamma]) that moves the loader in a periodic publish event while a
  simulation runs (connect it with :func:`add_visualizer`);
- :func:`record_cycle` - replays logged :class:`~wl_drake.loading_cycle.RunResult`\\ s
  into Meshcat as a recorded animation (one loader per run: several runs are drawn as
  semi-transparent ghosts in their trackers' colours), optionally paced in real time
  for a browser that watches live (:func:`serve_replay`, ``wl-drake run --meshcat``);
- :func:`record_cycle_html` - the same recording saved as one self-contained HTML file
  (``meshcat.StaticHtml()``) that plays offline (``wl-drake run --html FILE``).

The CLI replays logs rather than adding the system to the closed loop, because
:func:`~wl_drake.loading_cycle.build_loading_cycle` returns a built diagram and a
replay can pace itself for a viewer without slowing the simulation.

Scene tree (Drake's z-up world frame; ``<prefix>`` is ``loader`` for one run or the
tracker's name for ghosts)::

    /drake/site/ground, /drake/site/grid           ground slab and a 2 m grid
    /drake/site/obstacles/<name>                   each obstacle as a box
    /drake/site/margins/<name>                     its safety margin (translucent, rounded)
    /drake/site/poses/loading, .../unloading       outline markers of the two poses
    /drake/site/plan/<half name>                   planned rear-axle path of each half
    /drake/<prefix>/rear_body                      frame at the rear axle, yaw theta:
        hull, cab, joint, wheel_left, wheel_right
    /drake/<prefix>/front_body                     frame at the joint, yaw theta + gamma:
        hull, bucket, wheel_left, wheel_right
    /drake/<prefix>/trace/<k>                      driven rear-axle path, grown in pieces

The bodies are boxes of :class:`~wl_drake.model.VehicleParams`: the rear body spans
``rear_overhang`` behind the rear axle to the joint, the front body from the joint to
``front_overhang`` ahead of the front axle, and the wheels' outer faces are ``width``
apart, so the drawn machine is the footprint of :func:`~wl_drake.geometry.vehicle_polygons`
(tested). The bucket (:data:`~wl_drake.plotting.BUCKET_DEPTH` deep) is drawn ahead of
it, as in the 2D figures.
"""

from __future__ import annotations

import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.colors import to_rgb
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

from wl_drake.analysis.report.figures import (
    BUCKET_DEPTH,
    BUCKET_EXTRA_WIDTH,
    CONTROLLER_ORDER,
    OBSTACLE_COLORS,
    OBSTACLE_DEFAULT_COLOR,
    bucket_polygon,
    controller_color,
    rounded_rectangle,
)
from wl_drake.model import VehicleParams, axle_points, vehicle_polygons

LOADER_COLOR = "#f2b705"
"""Paint of the single loader (wheel-loader yellow)."""
GHOST_ALPHA = 0.5
"""Opacity of the loaders when several runs are drawn together."""
SITE_PATH = "/drake/site"
OBSTACLE_HEIGHTS = {"pile": 2.5, "truck": 2.8, "rock": 1.0}
"""Drawn heights of obstacles by name (m); drawing only, the planner works in the plane."""
OBSTACLE_DEFAULT_HEIGHT = 1.5
PLAN_COLORS = ("#101010", "#5a5a5a")
"""Planned rear-axle paths (pile -> truck, truck -> pile): dark, as the plan in the 2D tracking figures."""
POSE_COLOR = "#8a8a8a"
"""Outlines of the loading and unloading poses."""
PLAN_WIDTH = 0.07
"""Width of the strip drawn under each planned path (m)."""
TRACE_WIDTH = 0.22
"""Width of the driven-path ribbon in recordings (m); WebGL draws lines 1 pixel wide."""
TRACE_PIECE_S = 0.5
"""The driven trace appears in pieces of this duration (s) in a recording."""
RECORDING_FPS = 20.0
"""Frames per second of recordings: the default log rate (CycleSettings.log_period = 0.05 s)."""


def rgba(color, alpha: float = 1.0) -> Rgba:
    """A matplotlib colour (name, hex, tuple) as Drake's Rgba."""
    r, g, b = to_rgb(color)
    return Rgba(r, g, b, alpha)


# ---------------------------------------------------------------------------
# The machine
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class LoaderShape:
    """Drawn dimensions of the machine (m), derived from :class:`VehicleParams`."""

    params: VehicleParams
    wheel_radius: float
    wheel_width: float
    hull_bottom: float
    """Height of the underside of both hulls."""
    hull_top: float
    """Height of the top of both hulls (the ~2 m high bodies)."""

    @staticmethod
    def of(p: VehicleParams) -> "LoaderShape":
        # A 20 t loader has ~1.5 m tyres; shrink them for short machines so that the
        # wheels stay inside their body's length.
        r = float(min(0.75, 0.45 * min(p.L_r, p.L_f), 0.9 * p.rear_overhang + 0.3))
        return LoaderShape(params=p, wheel_radius=r, wheel_width=min(0.55, 0.2 * p.width), hull_bottom=0.45,
                           hull_top=2.0)

    @property
    def hull_width(self) -> float:
        """Hull between the tyres: the tyres' outer faces are ``width`` apart."""
        return self.params.width - 2.0 * self.wheel_width


def loader_frames(x, p: VehicleParams) -> tuple[RigidTransform, RigidTransform]:
    """Poses in the world of the rear-body frame (origin at the rear axle, x along theta)
    and of the front-body frame (origin at the joint, x along theta + gamma), on the ground."""
    x_r, y_r, theta, gamma = np.asarray(x, dtype=float)
    _, joint, _ = axle_points(np.array([x_r, y_r, theta, gamma]), p)
    X_rear = RigidTransform(RotationMatrix.MakeZRotation(theta), [x_r, y_r, 0.0])
    X_front = RigidTransform(RotationMatrix.MakeZRotation(theta + gamma), [joint[0], joint[1], 0.0])
    return X_rear, X_front


def _box(length: float, width: float, x0: float, z0: float, z1: float) -> tuple[Box, RigidTransform]:
    """A box from x0 to x0 + length along the body, centred across it, from z0 to z1."""
    return Box(length, width, z1 - z0), RigidTransform([x0 + 0.5 * length, 0.0, 0.5 * (z0 + z1)])


class LoaderDrawing:
    """One loader in a Meshcat scene under ``/drake/<prefix>``: created once, posed often."""

    def __init__(self, meshcat: Meshcat, p: VehicleParams, *, prefix: str = "loader", color=LOADER_COLOR,
                 alpha: float = 1.0):
        self.meshcat, self.params, self.prefix = meshcat, p, prefix
        self.root = f"/drake/{prefix}"
        self.rear_path, self.front_path = f"{self.root}/rear_body", f"{self.root}/front_body"
        self.color, self.alpha = color, alpha
        self.shape = LoaderShape.of(p)

    def add(self) -> None:
        """Create the bodies, joint, bucket and wheels (replacing earlier ones)."""
        p, s, a = self.params, self.shape, self.alpha
        paint, dark, steel = rgba(self.color, a), rgba("#2b2b2b", a), rgba("#6b6b6b", a)
        glass = rgba("#9cc3d5", a)
        hull_top = s.hull_top
        # Rear body: engine hood from the back to the cab, cab just behind the joint.
        shape, X = _box(p.rear_overhang + p.L_r, s.hull_width, -p.rear_overhang, s.hull_bottom, hull_top)
        self._object(f"{self.rear_path}/hull", shape, paint, X)
        cab_len = min(1.4, 0.8 * p.L_r)
        shape, X = _box(cab_len, 0.8 * s.hull_width, p.L_r - 0.15 - cab_len, hull_top, hull_top + 1.2)
        self._object(f"{self.rear_path}/cab", shape, glass, X)
        # The articulation joint: a vertical pin at the joint.
        self._object(f"{self.rear_path}/joint", Cylinder(0.3, hull_top - 0.2), steel,
                     RigidTransform([p.L_r, 0.0, 0.5 * hull_top + 0.1]))
        # Front body: from the joint to front_overhang ahead of the front axle.
        front_len = p.L_f + p.front_overhang
        shape, X = _box(front_len, s.hull_width, 0.0, s.hull_bottom, hull_top - 0.4)
        self._object(f"{self.front_path}/hull", shape, paint, X)
        shape, X = _box(BUCKET_DEPTH, p.width + BUCKET_EXTRA_WIDTH, front_len, 0.15, 1.15)
        self._object(f"{self.front_path}/bucket", shape, steel, X)
        # Wheels: cylinders with their axis across the body (Drake's Cylinder axis is z).
        tyre = Cylinder(s.wheel_radius, s.wheel_width)
        across = RotationMatrix.MakeXRotation(np.pi / 2)
        y_wheel = 0.5 * (p.width - s.wheel_width)
        for body, x_axle in ((self.rear_path, 0.0), (self.front_path, p.L_f)):
            for side, sign in (("left", 1.0), ("right", -1.0)):
                self._object(f"{body}/wheel_{side}", tyre, dark,
                             RigidTransform(across, [x_axle, sign * y_wheel, s.wheel_radius]))

    def _object(self, path: str, shape, color: Rgba, X: RigidTransform) -> None:
        self.meshcat.SetObject(path, shape, color)
        self.meshcat.SetTransform(path, X)

    def set_pose(self, x, time_in_recording: float | None = None) -> None:
        """Move both bodies to the rear-axle state ``x`` (recorded at ``time_in_recording``)."""
        X_rear, X_front = loader_frames(x, self.params)
        self.meshcat.SetTransform(self.rear_path, X_rear, time_in_recording)
        self.meshcat.SetTransform(self.front_path, X_front, time_in_recording)


# ---------------------------------------------------------------------------
# The site
# ---------------------------------------------------------------------------


def site_points(scenario, plan=None, extra=()) -> np.ndarray:
    """Points (M, 2) that a view of the site must contain: obstacles with their margins,
    both poses' footprints and buckets, the planned footprints and any ``extra`` paths."""
    p = scenario.vehicle
    pts = [rounded_rectangle(r, scenario.safety_distance, 4) for r in scenario.rectangles()]
    states = [np.asarray(scenario.loading_pose, float), np.asarray(scenario.unloading_pose, float)]
    if plan is not None:
        for half in plan.halves:
            states += list(half.x[::5])
    for x in states:
        pts += list(vehicle_polygons(x, p)) + [bucket_polygon(x, p)]
    for e in extra:
        e = np.asarray(e, float).reshape(-1, 2)
        pts.append(e[np.all(np.isfinite(e), axis=1)])
    return np.concatenate(pts)


def _flat_polygon_mesh(outline: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A fan of triangles (vertices 3xV, faces 3xF) filling a convex outline at height z."""
    c = outline.mean(axis=0)
    v = np.vstack([c, outline])
    n = len(outline)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)], dtype=np.int32).T
    return np.column_stack([v, np.full(len(v), z)]).T, faces


def ribbon_mesh(xy: np.ndarray, width: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat strip ``width`` wide along the polyline ``xy`` (K, 2) at height z: vertices
    3x2K and faces 3x(2K-2) for ``SetTriangleMesh``."""
    xy = np.asarray(xy, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-6])
    xy = xy[keep]
    if len(xy) < 2:  # standing still: a small square
        xy = np.vstack([xy[:1] - [0.5 * width, 0.0], xy[:1] + [0.5 * width, 0.0]])
    tangent = np.gradient(xy, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    left, right = xy + 0.5 * width * normal, xy - 0.5 * width * normal
    verts = np.empty((2 * len(xy), 3))
    verts[0::2, :2], verts[1::2, :2], verts[:, 2] = left, right, z
    k = np.arange(len(xy) - 1)
    faces = np.vstack([np.column_stack([2 * k, 2 * k + 1, 2 * k + 2]),
                       np.column_stack([2 * k + 1, 2 * k + 3, 2 * k + 2])]).astype(np.int32)
    return verts.T, faces.T


def draw_site(meshcat: Meshcat, scenario, plan=None, *, extra_points=()) -> None:
    """Ground, grid, obstacles, safety margins, the two poses and the planned paths."""
    pts = site_points(scenario, plan, extra_points)
    lo, hi = pts.min(axis=0) - 3.0, pts.max(axis=0) + 3.0
    lo, hi = np.floor(lo / 2.0) * 2.0, np.ceil(hi / 2.0) * 2.0
    size, mid = hi - lo, 0.5 * (lo + hi)
    meshcat.SetObject(f"{SITE_PATH}/ground", Box(size[0], size[1], 0.1), rgba("#cfc8b8"))
    meshcat.SetTransform(f"{SITE_PATH}/ground", RigidTransform([mid[0], mid[1], -0.05]))
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, 2.0), np.arange(lo[1], hi[1] + 1e-9, 2.0)
    start = np.vstack([np.column_stack([xs, np.full_like(xs, lo[1])]), np.column_stack([np.full_like(ys, lo[0]), ys])])
    end = np.vstack([np.column_stack([xs, np.full_like(xs, hi[1])]), np.column_stack([np.full_like(ys, hi[0]), ys])])
    z = np.full((len(start), 1), 0.005)
    meshcat.SetLineSegments(f"{SITE_PATH}/grid", np.hstack([start, z]).T, np.hstack([end, z]).T, 1.0,
                            rgba("#a9a293"))
    for obstacle, rect in zip(scenario.obstacles, scenario.rectangles()):
        color = OBSTACLE_COLORS.get(obstacle.name, OBSTACLE_DEFAULT_COLOR)
        h = OBSTACLE_HEIGHTS.get(obstacle.name, OBSTACLE_DEFAULT_HEIGHT)
        path = f"{SITE_PATH}/obstacles/{obstacle.name}"
        meshcat.SetObject(path, Box(rect.size[0], rect.size[1], h), rgba(color))
        meshcat.SetTransform(path, RigidTransform(RotationMatrix.MakeZRotation(rect.yaw),
                                                  [rect.center[0], rect.center[1], 0.5 * h]))
        # The margin is the set within safety_distance of the rectangle (rounded corners),
        # which the axle points keep out of: a translucent sheet with a solid rim.
        outline = rounded_rectangle(rect, scenario.safety_distance)
        verts, faces = _flat_polygon_mesh(outline, 0.02)
        meshcat.SetTriangleMesh(f"{SITE_PATH}/margins/{obstacle.name}/fill", verts, faces, rgba(color, 0.3))
        ring = np.vstack([outline, outline[:1]])
        meshcat.SetLine(f"{SITE_PATH}/margins/{obstacle.name}/rim",
                        np.column_stack([ring, np.full(len(ring), 0.03)]).T, 2.0, rgba(color))
    p = scenario.vehicle
    for name, pose in (("loading", scenario.loading_pose), ("unloading", scenario.unloading_pose)):
        for k, poly in enumerate(list(vehicle_polygons(np.asarray(pose, float), p)) + [bucket_polygon(pose, p)]):
            ring = np.vstack([poly, poly[:1]])
            meshcat.SetLine(f"{SITE_PATH}/poses/{name}/{k}", np.column_stack([ring, np.full(len(ring), 0.04)]).T,
                            2.0, rgba(POSE_COLOR))
    if plan is not None:
        for k, half in enumerate(plan.halves):
            xy = half.x[:, :2]
            path, z = f"{SITE_PATH}/plan/{half.name or k}", 0.16 + 0.02 * k
            color = rgba(PLAN_COLORS[k % len(PLAN_COLORS)])
            meshcat.SetLine(f"{path}/line", np.column_stack([xy, np.full(len(xy), z)]).T, 2.0, color)
            # A narrow strip under the line, because WebGL draws lines one pixel wide.
            meshcat.SetTriangleMesh(f"{path}/strip", *ribbon_mesh(xy, PLAN_WIDTH, z - 0.005), color)


def frame_site(meshcat: Meshcat, scenario, plan=None, *, extra_points=(), fov_deg: float = 75.0,
               elevation_deg: float = 58.0, azimuth_deg: float = -110.0) -> tuple[np.ndarray, np.ndarray]:
    """Point the perspective camera at the site from above and behind the loading pose.

    The camera looks at the centre of :func:`site_points` from ``elevation_deg`` above
    the ground, from the compass direction ``azimuth_deg`` relative to the loading
    heading (-110: behind the machine and to its right), far enough for a sphere around
    the site to fit Meshcat's vertical field of view. Returns (camera, target) in the world.
    """
    pts = site_points(scenario, plan, extra_points)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    # 0.8: the sphere is a loose bound of a flat site seen from above (measured framing).
    distance = 0.8 * radius / np.sin(np.radians(0.5 * fov_deg))
    heading = float(scenario.loading_pose[2]) + np.radians(azimuth_deg)
    el = np.radians(elevation_deg)
    target = np.array([centre[0], centre[1], 0.0])
    camera = target + distance * np.array([np.cos(el) * np.cos(heading), np.cos(el) * np.sin(heading), np.sin(el)])
    meshcat.SetCameraPose(camera, target)
    return camera, target


def light_site(meshcat: Meshcat, *, ambient: float = 1.2, sun: float = 2.2, sun_height: float = 40.0) -> None:
    """Lighting for a 20 m site: Meshcat's defaults light a 1 m robot at the origin.

    Its two point lights reach 10 m from the origin and its directional fill light is
    horizontal; here the point lights are off, the ambient light brighter and the fill
    light lifted ``sun_height`` m, so that it shines on the tops of the obstacles too.
    """
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    for name in ("PointLightNegativeX", "PointLightPositiveX"):
        meshcat.SetProperty(f"/Lights/{name}", "visible", False)
    meshcat.SetProperty("/Lights/AmbientLight/<object>", "intensity", ambient)
    meshcat.SetProperty("/Lights/FillLight/<object>", "intensity", sun)
    meshcat.SetTransform("/Lights/FillLight", RigidTransform([0.0, 0.0, sun_height]))


# ---------------------------------------------------------------------------
# The system
# ---------------------------------------------------------------------------


class LoaderVisualizer(LeafSystem):
    """Moves a loader in Meshcat from the vector input ``state`` = [x_r, y_r, theta, gamma].

    The initialisation event draws the site (:func:`draw_site`, :func:`frame_site`) and
    the machine; every ``publish_period`` a publish event poses the machine (recorded at
    the context time when ``meshcat.StartRecording()`` is active) and appends the rear
    axle to the driven trace, redrawn every ``trace_every`` publishes with ``SetLine``.
    The trace is visualisation output, not system state: it is reset at initialisation.
    """

    def __init__(self, meshcat: Meshcat, scenario, plan=None, *, prefix: str = "loader", color=LOADER_COLOR,
                 trace_color=None, alpha: float = 1.0, publish_period: float = 0.05, trace_every: int = 5,
                 draw_static: bool = True):
        super().__init__()
        self._meshcat, self._scenario, self._plan = meshcat, scenario, plan
        self._drawing = LoaderDrawing(meshcat, scenario.vehicle, prefix=prefix, color=color, alpha=alpha)
        self._trace_color = rgba(trace_color or controller_color("lpv"))
        self._trace_every = max(1, int(trace_every))
        self._draw_static = draw_static
        self._trace: list[tuple[float, float]] = []
        self._publishes = 0
        self._state_port = self.DeclareVectorInputPort("state", 4)
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    @property
    def trace_path(self) -> str:
        return f"{self._drawing.root}/trace"

    def _initialize(self, context) -> EventStatus:
        if self._draw_static:
            draw_site(self._meshcat, self._scenario, self._plan)
            frame_site(self._meshcat, self._scenario, self._plan)
            light_site(self._meshcat)
        self._drawing.add()
        self._trace, self._publishes = [], 0
        self._meshcat.Delete(self.trace_path)
        return EventStatus.Succeeded()

    def _publish(self, context) -> EventStatus:
        x = self._state_port.Eval(context)
        if not np.all(np.isfinite(x)):
            return EventStatus.DidNothing()
        self._drawing.set_pose(x, context.get_time())
        self._trace.append((float(x[0]), float(x[1])))
        self._publishes += 1
        if self._publishes % self._trace_every == 0 and len(self._trace) >= 2:
            xy = np.asarray(self._trace)
            self._meshcat.SetLine(self.trace_path, np.column_stack([xy, np.full(len(xy), 0.1)]).T, 3.0,
                                  self._trace_color)
        return EventStatus.Succeeded()


def add_visualizer(builder, state_port, meshcat: Meshcat, scenario, plan=None, *, name: str = "visualizer",
                   **kwargs) -> LoaderVisualizer:
    """Add a :class:`LoaderVisualizer` to ``builder`` and connect ``state_port`` to its input.

    ``state_port`` is an output port of a system in ``builder`` carrying [x_r, y_r,
    theta, gamma], e.g. a closed-loop plant's ``GetOutputPort("true_state")``. (The
    diagram of :func:`~wl_drake.loading_cycle.build_loading_cycle` is already built;
    for its runs use :func:`record_cycle` on the logs.)
    """
    vis = builder.AddNamedSystem(name, LoaderVisualizer(meshcat, scenario, plan, **kwargs))
    builder.Connect(state_port, vis.GetInputPort("state"))
    return vis


# ---------------------------------------------------------------------------
# Replays of logged runs
# ---------------------------------------------------------------------------


def make_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on the loopback interface only (the first free port of 7000-7099
    when ``port`` is None)."""
    # No real-time-rate plot: replays do not report a simulation's rate.
    return Meshcat(MeshcatParams(host="localhost", port=port, show_stats_plot=False))


def _ordered(names) -> list[str]:
    names = list(names)
    return [n for n in CONTROLLER_ORDER if n in names] + [n for n in names if n not in CONTROLLER_ORDER]


def record_cycle(meshcat: Meshcat, scenario, plan, results: Mapping[str, object], *,
                 realtime_rate: float | None = None,
                 frames_per_second: float = RECORDING_FPS) -> dict[str, LoaderDrawing]:
    """Replay logged runs into ``meshcat`` as one recorded animation and publish it.

    ``results`` maps a tracker name to a :class:`~wl_drake.loading_cycle.RunResult`. One
    run draws a yellow loader with its trace in the tracker's colour; several runs draw
    one semi-transparent loader per run in its tracker's colour. The driven rear-axle
    path grows in pieces of :data:`TRACE_PIECE_S` (their visibility is animated).
    With ``realtime_rate`` the frames are also sent as they are recorded, paced so that
    a browser watching live sees the cycle at that rate (1.0: real time). Returns the
    drawings by tracker name.
    """
    names = _ordered(results)
    if not names:
        raise ValueError("results: no runs to replay")
    ghosts = len(names) > 1
    draw_site(meshcat, scenario, plan, extra_points=[results[n].x[:, :2] for n in names])
    frame_site(meshcat, scenario, plan, extra_points=[results[n].x[:, :2] for n in names])
    light_site(meshcat)
    drawings = {}
    for n in names:
        d = LoaderDrawing(meshcat, scenario.vehicle, prefix=n if ghosts else "loader",
                          color=controller_color(n) if ghosts else LOADER_COLOR,
                          alpha=GHOST_ALPHA if ghosts else 1.0)
        d.add()
        meshcat.Delete(f"{d.root}/trace")
        drawings[n] = d
    meshcat.DeleteRecording()
    meshcat.StartRecording(frames_per_second, set_visualizations_while_recording=realtime_rate is not None)
    # Trace pieces: piece k holds samples [k n, (k + 1) n] and appears when its last one is reached.
    pieces = {}
    for i_run, n in enumerate(names):  # earlier trackers (NL, LPV) above later ones (LTI), as in the 2D figures
        r = results[n]
        dt = float(np.median(np.diff(r.t))) if len(r.t) > 1 else 1.0
        step = max(1, int(round(TRACE_PIECE_S / dt)))
        ends = list(range(step, len(r.t), step))
        if not ends or ends[-1] != len(r.t) - 1:
            ends.append(len(r.t) - 1)
        lst, begin = [], 0
        for e in ends:
            xy, begin = r.x[begin:e + 1, :2], e
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if len(xy) == 0:
                continue
            path = f"{drawings[n].root}/trace/{len(lst):04d}"
            verts, faces = ribbon_mesh(xy, TRACE_WIDTH, 0.1 + 0.01 * (len(names) - i_run))
            meshcat.SetTriangleMesh(path, verts, faces, rgba(controller_color(n)))
            meshcat.SetProperty(path, "visible", False, 0.0)
            lst.append((float(r.t[e]), path))
        pieces[n] = lst
    times = np.unique(np.concatenate([np.asarray(results[n].t, float) for n in names]))
    times = times[np.concatenate([[True], np.diff(np.floor(times * frames_per_second + 1e-9)) > 0])]
    wall0 = time.perf_counter()
    shown = {n: 0 for n in names}
    for t in times:
        for n in names:
            r = results[n]
            j = min(int(np.searchsorted(r.t, t + 1e-9)) - 1, len(r.t) - 1)
            if j < 0 or not np.all(np.isfinite(r.x[j])):
                continue
            drawings[n].set_pose(r.x[j], float(t))
            while shown[n] < len(pieces[n]) and pieces[n][shown[n]][0] <= t + 1e-9:
                meshcat.SetProperty(pieces[n][shown[n]][1], "visible", True, float(t))
                shown[n] += 1
        if realtime_rate:
            lag = (t - times[0]) / realtime_rate - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)
    meshcat.StopRecording()
    recording = meshcat.get_mutable_recording()
    recording.set_autoplay(True)
    recording.set_loop_mode(recording.LoopMode.kLoopRepeat)
    meshcat.PublishRecording()
    if realtime_rate is None:
        # The scene outside the animation (what a viewer sees before it plays): the start.
        for n in names:
            if np.all(np.isfinite(results[n].x[0])):
                drawings[n].set_pose(results[n].x[0])
    return drawings


EXTERNAL_REFERENCES = (
    # elements that load their src/href: http(s) or protocol-relative
    re.compile(r"""<(?:script|link|img|iframe|source|video|audio|embed)\b[^>]*"""
               r"""\b(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.IGNORECASE),
    # scripts and styles that fetch or import by literal URL
    re.compile(r"""\b(?:fetch|importScripts|import)\s*\(\s*["'`](?:https?:)?//""", re.IGNORECASE),
    re.compile(r"""\bimport\b[^;'"`]*\bfrom\s*["'`](?:https?:)?//""", re.IGNORECASE),
    re.compile(r"""(?:@import\s+|\burl\(\s*)["']?(?:https?:)?//""", re.IGNORECASE),
)


def external_references(html: str) -> list[str]:
    """What in ``html`` would load from the network: elements with an http(s) or
    protocol-relative src/href, and fetch/import/CSS url() of a literal URL. Empty for a
    page that works offline (``data:`` URLs and inline scripts are fine). URLs held in
    variables are not seen; the browser test opens the page with name resolution off."""
    return [m.group(0) for pattern in EXTERNAL_REFERENCES for m in pattern.finditer(html)]


def record_cycle_html(scenario, plan, results: Mapping[str, object], path, *,
                      meshcat: Meshcat | None = None) -> Path:
    """Record the runs (:func:`record_cycle`) and write ``meshcat.StaticHtml()`` to ``path``.

    The file holds the scene, the animation and Meshcat's JavaScript (three.js inlined),
    so it plays offline in a browser (open it, press play in the Animations panel; it
    also autoplays). Raises ValueError if the page would load a script from the network.
    """
    meshcat = meshcat or make_meshcat()
    record_cycle(meshcat, scenario, plan, results)
    html = meshcat.StaticHtml()
    bad = external_references(html)
    if bad:
        raise ValueError(f"Meshcat's StaticHtml references the network ({bad[0]}...); it would not play offline")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


def serve_replay(scenario, plan, results: Mapping[str, object], *, meshcat: Meshcat | None = None,
                 realtime_rate: float = 1.0, interactive: bool | None = None, say=None) -> Meshcat:
    """Replay the runs live in a Meshcat server and keep it up until the replay is over.

    Prints the URL (on stderr by default). When ``interactive`` (default: stdin is a
    TTY) it waits for Enter before playing, so there is time to open the page, and again
    before returning; the recording stays in the page's Animations panel for replaying.
    """
    say = say or (lambda msg: print(msg, file=sys.stderr, flush=True))
    meshcat = meshcat or make_meshcat()
    interactive = sys.stdin.isatty() if interactive is None else interactive
    say(f"Meshcat: open {meshcat.web_url()} in a browser")
    if interactive:
        input("press Enter to play the cycle ... ")
    record_cycle(meshcat, scenario, plan, results, realtime_rate=realtime_rate)
    say("replay finished; the Animations panel of the page replays it")
    if interactive:
        input("press Enter to stop the Meshcat server ... ")
    return meshcat
