r"""A logged run replayed on the multibody plant's own geometry, drawn by Drake's ``MeshcatVisualizer``.

The kinematic replay (:mod:`wl_drake.viz.recording`) draws boxes posed from the logged state. Here
the multibody plant itself (:mod:`wl_drake.plants.multibody`) is posed at each logged sample and
its SceneGraph geometry published through a ``MeshcatVisualizer`` into a Meshcat recording::

    MultibodyWheelLoader --query--> MeshcatVisualizer (prefix "multibody") --> Meshcat recording

- the rear frame: the free body at [x_r, y_r] with yaw theta, at the rest height, pitch and roll
  of the payload on board (:func:`~wl_drake.plants.multibody.rest_pose`);
- the articulation joint at gamma;
- each wheel turned by its centre's logged travel over its loaded radius, so the wheels roll
  (inner and outer wheels apart);
- the payload (``/drake/multibody/chassis/payload``) shown while any of it is on board, hidden
  from the instant the dump has emptied the bucket (the plant's own schedule,
  ``payload_until_s`` = the end of the plan's first half, as the cycle builder sets it).

The site (obstacles, margins, poses, planned path) is :func:`wl_drake.viz.draw_site`'s, beside
it; the plant's own 400 m ground is removed in favour of the site's. Scene tree::

    /drake/multibody/chassis/{rear_frame, front_frame, payload}/...   the bodies' visual geometry
    /drake/multibody/wheels/<wheel>_wheel/wheels/{tyre, spoke}         the wheels
    /drake/multibody_trace                                             the driven rear-axle path
    /drake/site/...                                                    the site

:func:`record_multibody_html` writes the recording as one self-contained HTML file;
:func:`serve_multibody_replay` plays it live in a Meshcat server.
"""

from __future__ import annotations

import base64
import re
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from wl_drake.model import axle_points
from wl_drake.plants.multibody import WHEEL_NAMES, make_multibody_plant, rest_pose
from wl_drake.sim import CycleSettings
from wl_drake.viz import (
    RECORDING_FPS,
    TRACE_WIDTH,
    controller_color,
    draw_site,
    external_references,
    frame_site,
    light_site,
    make_meshcat,
    rgba,
    ribbon_mesh,
)

PREFIX = "multibody"
"""The MeshcatVisualizer's prefix: the plant's geometry is under ``/drake/multibody``."""
PAYLOAD_PATH = f"/drake/{PREFIX}/chassis/payload"
TRACE_PATH = f"/drake/{PREFIX}_trace"
BODY_PATHS = tuple(f"/drake/{PREFIX}/chassis/{body}" for body in ("rear_frame", "front_frame", "payload")) + tuple(
    f"/drake/{PREFIX}/wheels/{wheel}_wheel" for wheel in WHEEL_NAMES)
"""The scene paths of the multibody bodies (each holds its visual geometry)."""


class MultibodyReplay:
    """The multibody plant with a ``MeshcatVisualizer`` on its query port, posed from logged states."""

    def __init__(self, meshcat: Meshcat, vehicle, settings: CycleSettings, payload_until_s: float):
        builder = DiagramBuilder()
        self.loader = builder.AddSystem(make_multibody_plant(vehicle, settings.multibody,
                                                             payload_until_s=payload_until_s, seed=settings.seed))
        # Illustration geometry: what a viewer sees (the collision tyres are the same cylinders).
        self.visualizer = MeshcatVisualizer.AddToBuilder(
            builder, self.loader.GetOutputPort("query"), meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix=PREFIX, delete_on_initialization_event=False))
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.model = self.loader.model
        self.plant_context = self.model.plant.GetMyMutableContextFromRoot(self.context)
        self.vehicle = vehicle
        self.params = self.loader.params
        full = self.params.bodies.payload_mass
        # One stiffness per payload state: the hydroelastic sinks are settled (0.2 s) per distinct mass.
        self._stiffness = {m: self.loader.axle_stiffness(m) for m in {0.0, full}}

    def wheel_angles(self, x: np.ndarray) -> np.ndarray:
        """Wheel angles (rad), (K, 4) in :data:`WHEEL_NAMES` order: each wheel centre's travel along
        its frame's heading over the loaded radius, from 0 at the first sample."""
        rear, _, front = axle_points(x, self.vehicle)
        half = self.params.wheels.track / 2.0
        radii = self.loader.statics(self.params.bodies.payload_mass)[1]
        angles = []
        for name in WHEEL_NAMES:
            centre, heading = (rear, x[:, 2]) if name.startswith("rear") else (front, x[:, 2] + x[:, 3])
            side = 1.0 if name.endswith("left") else -1.0
            points = centre + side * half * np.column_stack([-np.sin(heading), np.cos(heading)])
            mid = 0.5 * (heading[1:] + heading[:-1])
            along = np.sum(np.diff(points, axis=0) * np.column_stack([np.cos(mid), np.sin(mid)]), axis=1)
            radius = radii[0] if name.startswith("rear") else radii[1]
            angles.append(np.concatenate([[0.0], np.cumsum(along)]) / radius)
        return np.column_stack(angles)

    def pose(self, t: float, x, wheel_angles) -> None:
        """Set the plant's positions for the logged state ``x`` at time ``t`` (the payload as scheduled)."""
        self.context.SetTime(float(t))
        mass = self.loader.payload_on_board(float(t))
        x_r, y_r, theta, gamma = (float(c) for c in x)
        stiffness = self._stiffness[0.0 if mass == 0.0 else self.params.bodies.payload_mass]
        rest = rest_pose(self.params, self.vehicle, mass, gamma, stiffness)
        mbp, ctx = self.model.plant, self.plant_context
        mbp.SetFreeBodyPose(ctx, self.model.rear, RigidTransform(
            RollPitchYaw(rest.roll, rest.pitch, theta), [x_r, y_r, self.params.wheels.radius - rest.sink]))
        self.model.articulation.set_angle(ctx, gamma)
        for name, angle in zip(WHEEL_NAMES, wheel_angles):
            mbp.GetJointByName(f"{name}_axle").set_angle(ctx, float(angle))

    def publish(self) -> None:
        """Send the posed geometry (into the recording at the context's time, when recording)."""
        self.visualizer.ForcedPublish(self.visualizer.GetMyContextFromRoot(self.context))

    def emptied_at(self) -> float | None:
        """The first instant at which the bucket is empty (s), None if it never is."""
        changes = self.loader.payload_change_times()
        return next((t for t in changes if self.loader.payload_on_board(t) == 0.0), None)


def _frames(t: np.ndarray, x: np.ndarray, frames_per_second: float) -> np.ndarray:
    """Indices of the finite samples, at most one per recording frame."""
    ok = np.flatnonzero(np.all(np.isfinite(x), axis=1))
    frame = np.floor(t[ok] * frames_per_second + 1e-9)
    return ok[np.concatenate([[True], np.diff(frame) > 0])] if len(ok) else ok


def record_multibody(meshcat: Meshcat, scenario, plan, result, *, settings: CycleSettings | None = None,
                     controller: str = "lpv", realtime_rate: float | None = None,
                     frames_per_second: float = RECORDING_FPS) -> MultibodyReplay:
    """Replay ``result`` (a :class:`~wl_drake.sim.RunResult`) on the multibody geometry into ``meshcat``
    as one recorded animation beside the site, and publish it.

    ``settings``: the run's (its ``multibody`` parameters and ``seed``); ``controller`` colours the
    driven trace; with ``realtime_rate`` the frames are also sent as recorded, paced for a browser
    watching live. Returns the replay (its plant is left at the first sample).
    """
    settings = settings or CycleSettings()
    t, x = np.asarray(result.t, float), np.asarray(result.x, float)
    keep = _frames(t, x, frames_per_second)
    if len(keep) == 0:
        raise ValueError("result: no finite state to replay")
    draw_site(meshcat, scenario, plan, extra_points=[x[keep, :2]])
    frame_site(meshcat, scenario, plan, extra_points=[x[keep, :2]])
    light_site(meshcat)
    replay = MultibodyReplay(meshcat, scenario.vehicle, settings, plan.half_end(0))
    angles = replay.wheel_angles(x[keep])
    replay.pose(t[keep[0]], x[keep[0]], angles[0])
    replay.publish()  # the first publish sends the geometry
    meshcat.Delete(f"/drake/{PREFIX}/ground")  # the site's ground replaces the plant's 400 m slab
    meshcat.SetTriangleMesh(TRACE_PATH, *ribbon_mesh(x[keep, :2], TRACE_WIDTH, 0.1), rgba(controller_color(controller)))
    meshcat.DeleteRecording()
    meshcat.StartRecording(frames_per_second, set_visualizations_while_recording=realtime_rate is not None)
    meshcat.SetProperty(PAYLOAD_PATH, "visible", True, float(t[keep[0]]))
    emptied = replay.emptied_at()
    if emptied is not None and emptied <= t[keep[-1]]:
        meshcat.SetProperty(PAYLOAD_PATH, "visible", False, emptied)
    start = time.perf_counter() - t[keep[0]] / realtime_rate if realtime_rate else 0.0
    for k, i in enumerate(keep):
        replay.pose(t[i], x[i], angles[k])
        replay.publish()
        # Paced for a live viewer: sample i is due t_i / rate after the start.
        time.sleep(max(0.0, start + t[i] / realtime_rate - time.perf_counter()) if realtime_rate else 0.0)
    meshcat.StopRecording()
    animation = meshcat.get_mutable_recording()
    animation.set_autoplay(True)
    animation.set_loop_mode(animation.LoopMode.kLoopRepeat)
    meshcat.PublishRecording()
    replay.pose(t[keep[0]], x[keep[0]], angles[0])
    if realtime_rate is None:
        replay.publish()  # the scene outside the animation: the start
    return replay


def record_multibody_html(scenario, plan, result, path, *, settings: CycleSettings | None = None,
                          controller: str = "lpv", meshcat: Meshcat | None = None) -> Path:
    """:func:`record_multibody` into a fresh Meshcat and ``meshcat.StaticHtml()`` written to ``path``.

    The file holds the scene, the animation and Meshcat's JavaScript, so it plays offline. Raises
    ValueError if the page would load anything from the network (:func:`wl_drake.viz.external_references`).
    """
    meshcat = meshcat or make_meshcat()
    record_multibody(meshcat, scenario, plan, result, settings=settings, controller=controller)
    page = meshcat.StaticHtml()
    if external_references(page):
        raise ValueError(f"Meshcat's StaticHtml references the network ({external_references(page)[0]}...); "
                         "it would not play offline")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(page, encoding="utf-8")
    return target


def serve_multibody_replay(scenario, plan, result, *, settings: CycleSettings | None = None,
                           controller: str = "lpv", meshcat: Meshcat | None = None, realtime_rate: float = 1.0,
                           interactive: bool | None = None, say=None) -> Meshcat:
    """Replay the run live on the multibody geometry in a Meshcat server (``--meshcat``), as
    :func:`wl_drake.viz.serve_replay` does for the kinematic drawing: prints the URL, waits for Enter
    before playing and before returning when ``interactive`` (default: stdin is a TTY)."""
    meshcat = meshcat or make_meshcat()
    tell = say or (lambda msg: print(msg, file=sys.stderr, flush=True))
    wait = sys.stdin.isatty() if interactive is None else interactive
    tell(f"Meshcat: open {meshcat.web_url()} in a browser (the multibody plant's geometry)")
    if wait:
        input("press Enter to play the cycle ... ")
    record_multibody(meshcat, scenario, plan, result, settings=settings, controller=controller,
                     realtime_rate=realtime_rate)
    tell("replay finished; the Animations panel of the page replays it")
    if wait:
        input("press Enter to stop the Meshcat server ... ")
    return meshcat


_BLOB = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)")


def scene_paths(html: str) -> set[str]:
    """The ``/drake/...`` scene paths a Meshcat ``StaticHtml`` page sets: its commands are msgpack
    messages inlined as base64, so the paths are not in the page's text. Each path is read by its
    msgpack string header (fixstr, str8 or str16)."""
    paths = set()
    for blob in _BLOB.findall(html):
        data = base64.b64decode(blob)
        for match in re.finditer(rb"/drake/", data):
            s, head = match.start(), data[match.start() - 1]
            if 0xA0 <= head <= 0xBF:
                n = head - 0xA0
            elif data[s - 2] == 0xD9:
                n = head
            elif data[s - 3] == 0xDA:
                n = int.from_bytes(data[s - 2:s], "big")
            else:
                continue
            paths.add(data[s:s + n].decode("utf-8", "replace"))
    return paths
