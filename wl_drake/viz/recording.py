"""Replays of logged runs in Meshcat: recorded animations, live replays, offline HTML.

- :func:`record_cycle` - replays logged :class:`~wl_drake.sim.RunResult`\\ s into Meshcat
  as a recorded animation (one loader per run: several runs are drawn as semi-transparent
  ghosts in their trackers' colours), optionally paced in real time for a browser that
  watches live (:func:`serve_replay`, ``wl-drake run --meshcat``);
- :func:`record_cycle_html` - the same recording saved as one self-contained HTML file
  (``meshcat.StaticHtml()``) that plays offline (``wl-drake run --html FILE``).

The driven rear-axle path of each run is drawn under ``/drake/<prefix>/trace/<k>``, grown in
pieces whose visibility is animated.
"""

from __future__ import annotations

import logging
import re
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from wl_drake.viz.loader_drawing import GHOST_ALPHA, LOADER_COLOR, LoaderDrawing
from wl_drake.viz.site_drawing import draw_site, frame_site, light_site, ribbon_mesh
from wl_drake.viz.style import controller_color, rgba

TRACE_WIDTH = 0.22
"""Width of the driven-path ribbon in recordings (m); WebGL draws lines 1 pixel wide."""
TRACE_PIECE_S = 0.5
"""The driven trace appears in pieces of this duration (s) in a recording."""
RECORDING_FPS = 20.0
"""Frames per second of recordings: the default log rate (CycleSettings.log_period = 0.05 s)."""


def make_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on the loopback interface only (the first free port of 7000-7099
    when ``port`` is None).

    Drake's INFO line "Meshcat listening for connections at URL" is silenced: the server of an
    HTML recording is never visited, and :func:`serve_replay` prints the URL itself.
    """
    # pydrake's C++ log goes through the Python logger "drake", whose level it follows.
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(max(logging.WARNING, drake_log.getEffectiveLevel()))
    try:
        # No real-time-rate plot: replays do not report a simulation's rate.
        return Meshcat(MeshcatParams(host="localhost", port=port, show_stats_plot=False))
    finally:
        drake_log.setLevel(level)


def _add_trace_pieces(meshcat: Meshcat, root: str, result, color, z: float) -> list[tuple[float, str]]:
    """The driven path of ``result`` as hidden ribbon pieces under ``root/trace``; returns
    (time at which each piece appears, its path). Piece k holds samples [k n, (k + 1) n]
    (n samples per :data:`TRACE_PIECE_S`) and appears when its last sample is reached."""
    t, x = result.t, result.x
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    step = max(1, int(round(TRACE_PIECE_S / dt)))
    ends = list(range(step, len(t), step))
    if not ends or ends[-1] != len(t) - 1:
        ends.append(len(t) - 1)
    pieces, begin = [], 0
    for e in ends:
        xy, begin = x[begin : e + 1, :2], e
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) == 0:
            continue
        path = f"{root}/trace/{len(pieces):04d}"
        meshcat.SetTriangleMesh(path, *ribbon_mesh(xy, TRACE_WIDTH, z), rgba(color))
        meshcat.SetProperty(path, "visible", False, 0.0)
        pieces.append((float(t[e]), path))
    return pieces


def record_cycle(
    meshcat: Meshcat,
    scenario,
    plan,
    results: Mapping[str, object],
    *,
    realtime_rate: float | None = None,
    frames_per_second: float = RECORDING_FPS,
) -> dict[str, LoaderDrawing]:
    """Replay logged runs into ``meshcat`` as one recorded animation and publish it.

    ``results`` maps a tracker name to a :class:`~wl_drake.sim.RunResult`, in the order to
    draw them: earlier runs' traces lie above later ones' (callers pass the paper's order,
    :func:`wl_drake.control.ordered`, as in the 2D figures). One run draws a yellow loader
    with its trace in the tracker's colour; several runs draw one semi-transparent loader
    per run in its tracker's colour. The driven rear-axle path grows in pieces of
    :data:`TRACE_PIECE_S`. With ``realtime_rate`` the frames are also sent as they are
    recorded, paced so that a browser watching live sees the cycle at that rate (1.0: real
    time). Returns the drawings by tracker name.
    """
    names = list(results)
    if not names:
        raise ValueError("results: no runs to replay")
    ghosts = len(names) > 1
    paths = [results[n].x[:, :2] for n in names]
    draw_site(meshcat, scenario, plan, extra_points=paths)
    frame_site(meshcat, scenario, plan, extra_points=paths)
    light_site(meshcat)
    drawings = {}
    for n in names:
        d = LoaderDrawing(
            meshcat,
            scenario.vehicle,
            prefix=n if ghosts else "loader",
            color=controller_color(n) if ghosts else LOADER_COLOR,
            alpha=GHOST_ALPHA if ghosts else 1.0,
        )
        d.add()
        meshcat.Delete(f"{d.root}/trace")
        drawings[n] = d
    meshcat.DeleteRecording()
    meshcat.StartRecording(frames_per_second, set_visualizations_while_recording=realtime_rate is not None)
    pieces = {
        n: _add_trace_pieces(meshcat, drawings[n].root, results[n], controller_color(n), 0.1 + 0.01 * (len(names) - i))
        for i, n in enumerate(names)
    }
    times = np.unique(np.concatenate([np.asarray(results[n].t, float) for n in names]))
    times = times[np.concatenate([[True], np.diff(np.floor(times * frames_per_second + 1e-9)) > 0])]
    wall0 = time.perf_counter()
    shown = dict.fromkeys(names, 0)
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
    publish_recording(meshcat)
    if realtime_rate is None:
        # The scene outside the animation (what a viewer sees before it plays): the start.
        for n in names:
            if np.all(np.isfinite(results[n].x[0])):
                drawings[n].set_pose(results[n].x[0])
    return drawings


EXTERNAL_REFERENCES = (
    # elements that load their src/href: http(s) or protocol-relative
    re.compile(
        r"""<(?:script|link|img|iframe|source|video|audio|embed)\b[^>]*"""
        r"""\b(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""",
        re.IGNORECASE,
    ),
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


def record_cycle_html(scenario, plan, results: Mapping[str, object], path, *, meshcat: Meshcat | None = None) -> Path:
    """Record the runs (:func:`record_cycle`) and write ``meshcat.StaticHtml()`` to ``path``.

    The file holds the scene, the animation and Meshcat's JavaScript (three.js inlined),
    so it plays offline in a browser (open it, press play in the Animations panel; it
    also autoplays). Raises ValueError if the page would load a script from the network.
    """
    meshcat = meshcat or make_meshcat()
    record_cycle(meshcat, scenario, plan, results)
    return write_static_html(meshcat, path)


def publish_recording(meshcat: Meshcat) -> None:
    """Stop the recording and publish it, autoplaying in a loop."""
    meshcat.StopRecording()
    recording = meshcat.get_mutable_recording()
    recording.set_autoplay(True)
    recording.set_loop_mode(recording.LoopMode.kLoopRepeat)
    meshcat.PublishRecording()


def write_static_html(meshcat: Meshcat, path) -> Path:
    """Write ``meshcat.StaticHtml()`` to ``path``; ValueError if the page would load from the network."""
    html = meshcat.StaticHtml()
    bad = external_references(html)
    if bad:
        raise ValueError(f"Meshcat's StaticHtml references the network ({bad[0]}...); it would not play offline")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


def serve_replay(
    scenario,
    plan,
    results: Mapping[str, object],
    *,
    meshcat: Meshcat | None = None,
    realtime_rate: float = 1.0,
    interactive: bool | None = None,
    say=None,
) -> Meshcat:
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
