"""A whole working shift in Meshcat, as one offline HTML recording (``wl-drake operate --html FILE``).

The site is drawn once; the truck (box and safety margin) is moved, in the recording, to where it
stands at the start of each cycle; the loader follows the driven poses; each cycle's driven path
appears when the cycle ends. Drawn after the shift from its saved paths, so the shift itself keeps
nothing for it in memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from wl_drake.model import Rectangle
from wl_drake.viz.loader_drawing import LOADER_COLOR, LoaderDrawing
from wl_drake.viz.recording import make_meshcat, publish_recording, write_static_html
from wl_drake.viz.site_drawing import (
    OBSTACLE_DEFAULT_HEIGHT,
    OBSTACLE_HEIGHTS,
    SITE_PATH,
    draw_site,
    frame_site,
    light_site,
)
from wl_drake.viz.style import rgba, rounded_rectangle

TRUCK = "truck"
SHIFT_FPS = 2.0
"""Frames per second of a shift's recording: its paths are kept at 0.5 s."""


@dataclass
class CycleView:
    """What the recording shows of one cycle: its start, its truck, the poses [t, x, y, theta, gamma] driven."""

    t_start: float
    truck: Rectangle
    poses: np.ndarray


def _planar(rect: Rectangle, z: float = 0.0) -> RigidTransform:
    return RigidTransform(RotationMatrix.MakeZRotation(rect.yaw), [rect.center[0], rect.center[1], z])


def record_shift_html(scenario, cycles: list[CycleView], path):
    """Record the shift into a fresh Meshcat and write its self-contained HTML page to ``path``."""
    meshcat = make_meshcat()
    # The ground and the view reach the driven paths and every cycle's truck with its margin; the
    # site's unloading pose is not drawn: each cycle's moves with its truck.
    paths = [c.poses[:, 1:3] for c in cycles if len(c.poses)]
    paths += [rounded_rectangle(c.truck, scenario.safety_distance, 4) for c in cycles]
    draw_site(meshcat, scenario, None, extra_points=paths, unloading_pose=False)
    frame_site(meshcat, scenario, None, extra_points=paths)
    light_site(meshcat)
    site_truck = next(r for r in scenario.rectangles() if r.name == TRUCK)
    height = OBSTACLE_HEIGHTS.get(TRUCK, OBSTACLE_DEFAULT_HEIGHT)
    loader = LoaderDrawing(meshcat, scenario.vehicle, prefix="loader", color=LOADER_COLOR)
    loader.add()
    for k, c in enumerate(cycles):
        if len(c.poses) > 1:
            xy = c.poses[:, 1:3]
            meshcat.SetLine(
                f"/drake/shift/path/{k}", np.column_stack([xy, np.full(len(xy), 0.12)]).T, 2.0, rgba("#1f77b4", 0.7)
            )
            meshcat.SetProperty(f"/drake/shift/path/{k}", "visible", False)
    meshcat.DeleteRecording()
    meshcat.StartRecording(SHIFT_FPS, set_visualizations_while_recording=False)
    # The margin's vertices are drawn about the site's truck: moved by the rigid motion to the new one.
    to_site = _planar(site_truck).inverse()
    for k, c in enumerate(cycles):
        meshcat.SetTransform(f"{SITE_PATH}/obstacles/{TRUCK}", _planar(c.truck, 0.5 * height), c.t_start)
        meshcat.SetTransform(f"{SITE_PATH}/margins/{TRUCK}", _planar(c.truck) @ to_site, c.t_start)
        for row in c.poses:
            loader.set_pose(row[1:5], float(row[0]))
        if len(c.poses) > 1:
            meshcat.SetProperty(f"/drake/shift/path/{k}", "visible", True, float(c.poses[-1, 0]))
    publish_recording(meshcat)
    return write_static_html(meshcat, path)
