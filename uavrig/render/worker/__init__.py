"""The render worker process (``python -m uavrig.render.worker.main JOB.json``): the 3-D view, overlays, tiling
and encoding. It sets ``MUJOCO_GL`` before MuJoCo is imported; nothing in the parent imports it.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".scene": ("WORK_MARGIN", "WORK_MIN_SIZE", "RigRenderer"),
    ".overlay": (
        "TARGET_COLOUR", "TRAIL_COLOUR", "CHART_BACKGROUND", "CHART_COLOURS", "overlay_font_size", "font_for",
        "draw_text", "draw_marks", "StripChart"
    ),
    ".writer": (
        "BACKGROUND", "TILE_GAP", "CHART_FRACTION", "X264_ARGS", "ensure_ffmpeg", "Compositor", "write_video",
        "write_still"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
