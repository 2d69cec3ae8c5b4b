r"""A logged run replayed on a plant's own geometry: the plant poses and publishes its bodies (a
:class:`BodyReplay`, e.g. :class:`wl_drake.plants.multibody.MultibodyReplay`), this module draws the
site beside it and records the frames into one Meshcat animation.

The kinematic replay (:mod:`wl_drake.viz.recording`) draws boxes posed from the logged state; a
plant with geometry of its own draws itself through the hook, which viz knows only by its
interface (no plant is named here). The site (obstacles, margins, poses, planned path) is
:func:`wl_drake.viz.draw_site`'s, under ``/drake/site``.

:func:`record_body_html` writes the recording as one self-contained HTML file;
:func:`serve_body_replay` plays it live in a Meshcat server.
"""

from __future__ import annotations

import base64
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np
from pydrake.geometry import Meshcat

from wl_drake.viz.recording import RECORDING_FPS, TRACE_WIDTH, make_meshcat, write_static_html
from wl_drake.viz.site_drawing import draw_site, frame_site, light_site, ribbon_mesh
from wl_drake.viz.style import controller_color, rgba


class BodyReplay(Protocol):
    """A plant's own geometry, posed from logged samples and published into a Meshcat."""

    trace_path: str
    """Where the driven rear-axle path is drawn."""
    replaced_paths: tuple[str, ...]
    """The plant's scene paths the site replaces (removed after the first publish: its ground)."""

    def set_samples(self, t: np.ndarray, x: np.ndarray) -> None:
        """The samples to be drawn: (K,) times, (K, 4) states [x_r, y_r, theta, gamma]."""

    def pose_sample(self, k: int) -> None:
        """Pose the geometry at sample ``k``."""

    def publish(self) -> None:
        """Send the posed geometry (into the recording at its time, when recording)."""

    def visibility(self, t_first: float, t_last: float) -> list[tuple[str, bool, float]]:
        """(path, visible, time) changes of the recording between the first and the last sample."""


ReplayFactory = Callable[[Meshcat], BodyReplay]
"""Makes a plant's :class:`BodyReplay` drawing into a given Meshcat."""


def _frames(t: np.ndarray, x: np.ndarray, frames_per_second: float) -> np.ndarray:
    """Indices of the finite samples, at most one per recording frame."""
    ok = np.flatnonzero(np.all(np.isfinite(x), axis=1))
    frame = np.floor(t[ok] * frames_per_second + 1e-9)
    return ok[np.concatenate([[True], np.diff(frame) > 0])] if len(ok) else ok


def record_body_replay(
    meshcat: Meshcat,
    scenario,
    plan,
    result,
    make_replay: ReplayFactory,
    *,
    controller: str = "lpv",
    realtime_rate: float | None = None,
    frames_per_second: float = RECORDING_FPS,
) -> BodyReplay:
    """Replay ``result`` (a run's logs: ``t``, ``x``) on the geometry ``make_replay(meshcat)`` poses,
    as one recorded animation beside the site, and publish it.

    ``controller`` colours the driven trace; with ``realtime_rate`` the frames are also sent as
    recorded, paced for a browser watching live. Returns the replay (posed at the first sample).
    """
    t, x = np.asarray(result.t, float), np.asarray(result.x, float)
    keep = _frames(t, x, frames_per_second)
    if len(keep) == 0:
        raise ValueError("result: no finite state to replay")
    draw_site(meshcat, scenario, plan, extra_points=[x[keep, :2]])
    frame_site(meshcat, scenario, plan, extra_points=[x[keep, :2]])
    light_site(meshcat)
    replay = make_replay(meshcat)
    replay.set_samples(t[keep], x[keep])
    replay.pose_sample(0)
    replay.publish()  # the first publish sends the geometry
    for path in replay.replaced_paths:
        meshcat.Delete(path)
    meshcat.SetTriangleMesh(
        replay.trace_path, *ribbon_mesh(x[keep, :2], TRACE_WIDTH, 0.1), rgba(controller_color(controller))
    )
    meshcat.DeleteRecording()
    meshcat.StartRecording(frames_per_second, set_visualizations_while_recording=realtime_rate is not None)
    for path, visible, when in replay.visibility(float(t[keep[0]]), float(t[keep[-1]])):
        meshcat.SetProperty(path, "visible", visible, when)
    start = time.perf_counter() - t[keep[0]] / realtime_rate if realtime_rate else 0.0
    for k, i in enumerate(keep):
        replay.pose_sample(k)
        replay.publish()
        # Paced for a live viewer: sample i is due t_i / rate after the start.
        time.sleep(max(0.0, start + t[i] / realtime_rate - time.perf_counter()) if realtime_rate else 0.0)
    meshcat.StopRecording()
    animation = meshcat.get_mutable_recording()
    animation.set_autoplay(True)
    animation.set_loop_mode(animation.LoopMode.kLoopRepeat)
    meshcat.PublishRecording()
    replay.pose_sample(0)
    if realtime_rate is None:
        replay.publish()  # the scene outside the animation: the start
    return replay


def record_body_html(
    scenario, plan, result, path, make_replay: ReplayFactory, *, controller: str = "lpv", meshcat: Meshcat | None = None
) -> Path:
    """:func:`record_body_replay` into a fresh Meshcat and ``meshcat.StaticHtml()`` written to ``path``.

    The file holds the scene, the animation and Meshcat's JavaScript, so it plays offline. Raises
    ValueError if the page would load anything from the network (:func:`wl_drake.viz.external_references`).
    """
    meshcat = meshcat or make_meshcat()
    record_body_replay(meshcat, scenario, plan, result, make_replay, controller=controller)
    return write_static_html(meshcat, path)


def serve_body_replay(
    scenario,
    plan,
    result,
    make_replay: ReplayFactory,
    *,
    controller: str = "lpv",
    meshcat: Meshcat | None = None,
    realtime_rate: float = 1.0,
    interactive: bool | None = None,
    say=None,
) -> Meshcat:
    """Replay the run live on the plant's geometry in a Meshcat server (``--meshcat``), as
    :func:`wl_drake.viz.serve_replay` does for the kinematic drawing: prints the URL, waits for Enter
    before playing and before returning when ``interactive`` (default: stdin is a TTY)."""
    meshcat = meshcat or make_meshcat()
    tell = say or (lambda msg: print(msg, file=sys.stderr, flush=True))
    wait = sys.stdin.isatty() if interactive is None else interactive
    tell(f"Meshcat: open {meshcat.web_url()} in a browser (the plant's own geometry)")
    if wait:
        input("press Enter to play the cycle ... ")
    record_body_replay(meshcat, scenario, plan, result, make_replay, controller=controller, realtime_rate=realtime_rate)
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
                n = int.from_bytes(data[s - 2 : s], "big")
            else:
                continue
            paths.add(data[s : s + n].decode("utf-8", "replace"))
    return paths
