"""Video and frames, the parent side: settings and tracks shared with the worker, the launcher, MP4 output
(docs/rendering.md). The worker process is ``uavrig.render.worker``.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".frames": ("render_run_frame", "render_states"),
    ".base": (
        "BACKEND_FAILED", "PROP_RADIUS", "LOAD_RADIUS", "FRAMINGS", "RenderError", "RenderBackendError",
        "RenderSettings", "Track", "run_label", "view_box", "frame_times", "overlay_lines", "check_size",
        "tile_layout"
    ),
    ".launch": ("BACKENDS", "INSTALL_HINT", "backend_candidates", "run_worker"),
    ".video": (
        "DEFAULT_FPS", "DEFAULT_SIZE", "FPS_RANGE", "parse_fps", "parse_size", "read_video",
        "render_compare_video", "render_run_video", "render_tracks_video", "video_fingerprint",
        "video_is_current"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
