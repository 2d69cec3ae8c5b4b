"""Drawing the site and the machine: Meshcat systems and recordings, shared drawing style."""

from wl_drake.viz.meshcat import (
    EXTERNAL_REFERENCES,
    GHOST_ALPHA,
    LOADER_COLOR,
    OBSTACLE_DEFAULT_HEIGHT,
    OBSTACLE_HEIGHTS,
    PLAN_COLORS,
    PLAN_WIDTH,
    POSE_COLOR,
    RECORDING_FPS,
    SITE_PATH,
    TRACE_PIECE_S,
    TRACE_WIDTH,
    LoaderDrawing,
    LoaderShape,
    LoaderVisualizer,
    add_visualizer,
    draw_site,
    external_references,
    frame_site,
    light_site,
    loader_frames,
    make_meshcat,
    record_cycle,
    record_cycle_html,
    rgba,
    ribbon_mesh,
    serve_replay,
    site_points,
)

__all__ = ["EXTERNAL_REFERENCES", "GHOST_ALPHA", "LOADER_COLOR", "LoaderDrawing", "LoaderShape", "LoaderVisualizer", "OBSTACLE_DEFAULT_HEIGHT", "OBSTACLE_HEIGHTS", "PLAN_COLORS", "PLAN_WIDTH", "POSE_COLOR", "RECORDING_FPS", "SITE_PATH", "TRACE_PIECE_S", "TRACE_WIDTH", "add_visualizer", "draw_site", "external_references", "frame_site", "light_site", "loader_frames", "make_meshcat", "record_cycle", "record_cycle_html", "rgba", "ribbon_mesh", "serve_replay", "site_points"]
