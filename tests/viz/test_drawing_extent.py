"""Issue 28 item 12: the shift's recording draws the ground under every truck and no unused pose;
burden.png's legend hides no marker."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from wl_drake.analysis.report import burden_figure
from wl_drake.site.truck import TruckPose, place_truck
from wl_drake.viz import shift_recording
from wl_drake.viz.shift_recording import TRUCK, CycleView, record_shift_html
from wl_drake.viz.site_drawing import SITE_PATH
from wl_drake.viz.style import rounded_rectangle

pytestmark = pytest.mark.unit

MARKER_PX = 5.0
"""Half the size of a marker, in pixels, that must keep clear of the legend too."""


class _Recorder:
    """Stands in for Meshcat: records each call (name, args)."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args, **kwargs: self.calls.append((name, args))


def _recorded(monkeypatch, scenario, views) -> _Recorder:
    meshcat = _Recorder()
    monkeypatch.setattr(shift_recording, "make_meshcat", lambda: meshcat)
    monkeypatch.setattr(shift_recording, "publish_recording", lambda m: None)
    monkeypatch.setattr(shift_recording, "write_static_html", lambda m, path: path)
    record_shift_html(scenario, views, "shift.html")
    return meshcat


def test_the_shift_s_ground_reaches_every_truck_and_no_unused_pose_is_drawn(monkeypatch, default_scenario):
    # Trucks placed far from the site's own (a wide --truck-region), and a cycle that drove nowhere near them.
    poses = [TruckPose(-14.0, 24.0, 0.4), TruckPose(20.0, 20.0, -0.3)]
    trucks = [next(r for r in place_truck(default_scenario, p).rectangles() if r.name == TRUCK) for p in poses]
    still = np.array([[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.5, 0.0, 0.0, 0.0]])
    meshcat = _recorded(monkeypatch, default_scenario, [CycleView(20.0 * k, t, still) for k, t in enumerate(trucks)])
    ground = next(args for name, args in meshcat.calls if name == "SetObject" and args[0] == f"{SITE_PATH}/ground")
    where = next(args for name, args in meshcat.calls if name == "SetTransform" and args[0] == f"{SITE_PATH}/ground")
    box, centre = ground[1], where[1].translation()[:2]
    half = 0.5 * np.array([box.width(), box.depth()])
    for truck in trucks:
        corners = rounded_rectangle(truck, default_scenario.safety_distance, 4)
        assert np.all(np.abs(corners - centre) <= half), (truck.center, centre, half)
    drawn = {args[0] for name, args in meshcat.calls if args and isinstance(args[0], str)}
    assert not any(p.startswith(f"{SITE_PATH}/poses/unloading") for p in drawn)  # the truck moves it each cycle
    assert any(p.startswith(f"{SITE_PATH}/poses/loading") for p in drawn)


def _burden(nl_max_at_5_s: float) -> dict:
    horizons = [5, 10, 20, 40]

    def cell(median, spread, top):
        return {"median_s": median, "p5_s": median / spread, "p95_s": median * spread, "max_s": top}

    return {
        "horizons": horizons,
        "controllers": {
            "nl": {str(h): cell(3e-3 * h / 5, 1.5, nl_max_at_5_s if h == 5 else 2e-2 * h / 5) for h in horizons},
            "lpv": {str(h): cell(3e-4 * h / 5, 1.3, 1e-3 * h / 5) for h in horizons},
            "lti": {str(h): cell(3.2e-4 * h / 5, 1.3, 1.1e-3 * h / 5) for h in horizons},
        },
    }


def test_the_burden_legend_hides_no_marker():
    """On a busy machine NL-MPC's maximum at N = 5 sits at the top left, where the legend was."""
    for nl_max in (8e-3, 0.2):
        fig = burden_figure(_burden(nl_max))
        FigureCanvasAgg(fig).draw()
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        box = ax.get_legend().get_window_extent(renderer).padded(MARKER_PX)
        for line in ax.get_lines():
            xy = ax.transData.transform(np.column_stack(line.get_data()).astype(float))
            under = (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)
            assert not under.any(), (nl_max, line.get_label(), xy[under])
