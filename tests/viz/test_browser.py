"""The saved Meshcat recording renders in a real browser, offline.

Headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it) opens the HTML file
from disk with name resolution disabled, so nothing can come from the network, and takes
screenshots with software WebGL. The recording must differ substantially from an empty
Meshcat scene, show the loader's yellow and the pile's brown, and play: the loader moves
between an early and a late screenshot.

Without Chromium the test fails in CI (``CI=true``) and is skipped elsewhere.
"""

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from wl_drake import viz as vis
from wl_drake.model import VehicleParams
from wl_drake.planning import Plan, PlanHalf, driving_direction
from wl_drake.sim import RunResult
from wl_drake.site import load_scenario

pytestmark = pytest.mark.system

WINDOW = (1024, 768)


def _rgb(png: Path) -> np.ndarray:
    img = imread(png)[..., :3]
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    return (img * 255.0).round().astype(int)


def _loader_yellow(img: np.ndarray) -> np.ndarray:
    # Lit or shaded, the loader's paint is ~(215-230, 175-200, 45-70); Meshcat's own x axis
    # (~(207, 140-180, 84)) must not count.
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 170) & (g > 150) & (b < 78) & (g - b > 100)


def _pile_brown(img: np.ndarray) -> np.ndarray:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    sat = (r - b) / np.maximum(r, 1)
    return (r > g) & (g > b) & (r - b > 40) & (r - b <= 110) & (sat > 0.3) & (sat < 0.7)


def _scene(tmp_path: Path) -> tuple[Path, Path]:
    """The default site with a synthetic run (reverse 3 m out of the pile and back), and an empty scene."""
    scenario = load_scenario()
    n, ts = 20, 0.2
    t = ts * np.arange(n + 1)
    xs = -3.0 * np.sin(np.linspace(0.0, np.pi / 2, n + 1))
    x = np.column_stack([xs, np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    v = np.gradient(xs, t)
    halves = [
        PlanHalf("pile_to_truck", t, x, np.column_stack([v, 0 * v]), driving_direction(v)),
        PlanHalf("truck_to_pile", t, x[::-1].copy(), np.column_stack([-v[::-1], 0 * v]), driving_direction(-v)),
    ]
    plan = Plan("default", "0" * 64, ts, n, VehicleParams().__dict__.copy(), halves)
    tl = np.arange(0.0, 2 * plan.half_duration + 1e-9, 0.05)
    xl = np.column_stack([np.interp(tl, t, xs), np.zeros_like(tl), np.zeros_like(tl), 0.3 * np.sin(tl)])
    z = np.zeros(0)
    run = RunResult(
        tl,
        xl,
        0 * tl,
        np.zeros((len(tl), 2)),
        xl.copy(),
        z,
        z.astype(bool),
        [],
        z.astype(bool),
        z,
        np.zeros((0, 2)),
        0.0,
        float(tl[-1]),
    )
    meshcat = vis.make_meshcat()
    page = vis.record_cycle_html(scenario, plan, {"lpv": run}, tmp_path / "cycle.html", meshcat=meshcat)
    empty = tmp_path / "empty.html"
    empty.write_text(vis.make_meshcat().StaticHtml())
    return page, empty


@pytest.mark.slow  # 14 s: a cycle simulated, a browser started
def test_recording_renders_offline_in_chromium(tmp_path, chromium_screenshots):
    page, empty = _scene(tmp_path)
    assert vis.external_references(page.read_text()) == []
    early, late, blank = tmp_path / "early.png", tmp_path / "late.png", tmp_path / "empty.png"
    # Virtual time runs at about real time with software WebGL: small budgets keep this short.
    chromium_screenshots([(page, early, 2500), (page, late, 6500), (empty, blank, 2500)], window=WINDOW)
    a, b, e = _rgb(early), _rgb(late), _rgb(blank)

    changed = np.abs(a - e).sum(axis=-1) > 30
    assert changed.mean() > 0.02, f"the recording looks like an empty scene ({changed.mean():.1%} of pixels differ)"
    # Colour detectors, checked on the empty scene first so that they cannot pass by accident.
    assert _loader_yellow(e).sum() < 50 and _pile_brown(e).sum() < 50
    assert _loader_yellow(a).sum() > 2000, "no loader-yellow pixels"
    assert _pile_brown(a).sum() > 5000, "no pile-brown pixels"
    # The animation plays offline: the loader has moved between the two screenshots.
    moved = (_loader_yellow(a) != _loader_yellow(b)).sum()
    assert moved > 500, f"the loader did not move between the screenshots ({moved} pixels changed)"
