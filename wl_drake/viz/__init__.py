"""Drawing the site and the machine: shared drawing style, Meshcat systems and recordings, and the
replay of a plant that draws itself (:class:`BodyReplay`).

Names trackers only as data (colours by name); the order in which several runs are drawn is
the caller's (viz does not import :mod:`wl_drake.control`).
"""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(__name__, {
    "wl_drake.viz.body_replay": ("BodyReplay", "ReplayFactory", "record_body_html", "record_body_replay",
                                 "scene_paths", "serve_body_replay"),
    "wl_drake.viz.loader_drawing": ("GHOST_ALPHA", "LOADER_COLOR", "LoaderDrawing", "LoaderShape", "LoaderVisualizer",
                                    "add_visualizer", "loader_frames"),
    "wl_drake.viz.recording": ("EXTERNAL_REFERENCES", "RECORDING_FPS", "TRACE_PIECE_S", "TRACE_WIDTH",
                               "external_references", "make_meshcat", "record_cycle", "record_cycle_html",
                               "serve_replay"),
    "wl_drake.viz.site_drawing": ("OBSTACLE_DEFAULT_HEIGHT", "OBSTACLE_HEIGHTS", "PLAN_COLORS", "PLAN_WIDTH",
                                  "POSE_COLOR", "SITE_PATH", "draw_site", "frame_site", "light_site", "ribbon_mesh",
                                  "site_points"),
    "wl_drake.viz.style": ("BUCKET_DEPTH", "BUCKET_EXTRA_WIDTH", "CONTROLLER_COLORS", "HALF_COLORS", "HALF_LABELS",
                           "OBSTACLE_COLORS", "OBSTACLE_DEFAULT_COLOR", "bucket_polygon", "controller_color",
                           "obstacle_color", "rgba", "rounded_rectangle"),
})

__all__ = ["BUCKET_DEPTH", "BUCKET_EXTRA_WIDTH", "BodyReplay", "ReplayFactory", "CONTROLLER_COLORS", "EXTERNAL_REFERENCES", "GHOST_ALPHA", "HALF_COLORS", "HALF_LABELS", "LOADER_COLOR", "LoaderDrawing", "LoaderShape", "LoaderVisualizer", "OBSTACLE_COLORS", "OBSTACLE_DEFAULT_COLOR", "OBSTACLE_DEFAULT_HEIGHT", "OBSTACLE_HEIGHTS", "PLAN_COLORS", "PLAN_WIDTH", "POSE_COLOR", "RECORDING_FPS", "SITE_PATH", "TRACE_PIECE_S", "TRACE_WIDTH", "add_visualizer", "bucket_polygon", "controller_color", "draw_site", "external_references", "frame_site", "light_site", "loader_frames", "make_meshcat", "obstacle_color", "record_body_html", "record_body_replay", "record_cycle", "record_cycle_html", "rgba", "ribbon_mesh", "rounded_rectangle", "scene_paths", "serve_body_replay", "serve_replay", "site_points"]
