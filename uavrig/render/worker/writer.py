"""Composing and encoding frames in the render worker: the tiles of one or several runs (each the
rig's view, framed on the runs' working area, with the reference target, the load's trail, the text
overlay and optionally the strip chart under it), written to an H.264 file with mediapy or as one
still image.

Call only inside the render worker (see :mod:`uavrig.render.launch`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.progress import Progress
from uavrig.render.base import (
    RenderSettings,
    Track,
    check_size,
    ffmpeg_exe,
    frame_times,
    overlay_lines,
    tile_layout,
    view_box,
)

BACKGROUND = (24, 26, 30)
TILE_GAP = 4  # [px] between tiles
CHART_FRACTION = 0.3  # of a tile's height, for the strip chart under the view
# x264's "veryfast" preset: faster than its default, for slightly larger files (docs/rendering.md).
X264_ARGS = ["-preset", "veryfast"]
_TRAIL_STEP = 1 / 60  # [s] between the trail's points


def ensure_ffmpeg() -> str:
    """Point mediapy at an ffmpeg (:func:`uavrig.render.base.ffmpeg_exe`); returns it."""
    import mediapy

    exe = ffmpeg_exe()
    mediapy.set_ffmpeg(exe)
    return exe


class Compositor:
    """The frames of one or several tracks, tiled, at any time (see the module docstring).

    Args:
        tracks: The runs.
        size: (width, height) of the whole frame [px].
        settings: How to render (its size is replaced by the tiles').

    Raises:
        RenderBackendError: when the OpenGL context cannot be created.

    """

    def __init__(self, tracks: Sequence[Track], size: tuple[int, int], settings: RenderSettings | None = None) -> None:
        from uavrig.render.worker.overlay import StripChart
        from uavrig.render.worker.scene import RigRenderer

        if not tracks:
            raise ValueError("no runs to render")
        self.tracks = list(tracks)
        self.width, self.height = width, height = size
        base = settings or RenderSettings()
        self.settings = base
        self.duration = max(tr.duration for tr in self.tracks)
        probe = RigRenderer(self.tracks[0].params, replace(base, width=16, height=16), gl=False)
        if base.framing == "work":  # one box for all tiles: the runs are seen at the same scale
            box = probe.work_box([tr.x for tr in self.tracks], [tr.reference for tr in self.tracks])
        else:
            box = view_box(probe.params)
        chart = CHART_FRACTION if base.plots else 0.0
        aspect = (box[1] - box[0]) / ((box[3] - box[2]) / (1.0 - chart))
        self.rows, self.cols = rows, cols = tile_layout(len(self.tracks), (width, height), aspect)
        gap = TILE_GAP if len(self.tracks) > 1 else 0
        self.gap = gap
        self.tw, self.th = tw, th = (width - gap * (cols - 1)) // cols, (height - gap * (rows - 1)) // rows
        self.ch = ch = int(round(th * chart)) if base.plots else 0
        view = replace(base, width=tw, height=th - ch)
        self.renderers: list[RigRenderer] = []
        try:
            for tr in self.tracks:
                self.renderers.append(RigRenderer(tr.params, view, box=box))
            self.charts = [StripChart(tr, tw, ch, self.duration) for tr in self.tracks] if ch >= 24 else []
            self._trails = [self._load_path(r, tr) for r, tr in zip(self.renderers, self.tracks, strict=True)]
        except BaseException:
            self.close()
            raise
        self.off_x = (width - cols * tw - (cols - 1) * gap) // 2
        self.off_y = (height - rows * th - (rows - 1) * gap) // 2
        self.canvas = np.empty((height, width, 3), dtype=np.uint8)

    def _load_path(self, r: Any, tr: Track) -> tuple[np.ndarray, np.ndarray]:
        """(times, world positions (n, 3)) of the load on a fine grid, for the trail."""
        if not self.settings.trail > 0:
            return np.zeros(0), np.zeros((0, 3))
        times = np.arange(0.0, tr.duration + 1e-9, _TRAIL_STEP)
        pos = np.empty((times.size, 3))
        for i, x in enumerate(tr.state_at(times)):
            r.set_state(x, None)
            pos[i] = r.load_position()
        return times, pos

    def frame(self, t: float) -> np.ndarray:
        """The frame (height, width, 3) uint8 at time ``t`` [s] (each run held at its end)."""
        from uavrig.render.worker.overlay import draw_marks

        s = self.settings
        canvas = self.canvas
        canvas[:] = BACKGROUND
        tt = np.array([t])
        for i, (tr, r) in enumerate(zip(self.tracks, self.renderers, strict=True)):
            x, ref = tr.state_at(tt)[0], tr.reference_at(tt)[0]
            img = r.render(x, reference=ref, text=())
            trail = None
            if s.trail > 0:
                times, pos = self._trails[i]
                tc = min(t, tr.duration)
                keep = (times > tc - s.trail) & (times < tc)
                trail = r.project(np.vstack([pos[keep], r.load_position()]))
            target = r.project(np.array([ref[0], 0.0, ref[1]])) if s.target else None
            radius = max(6.0, min(img.shape[0], img.shape[1]) / 28)
            draw_marks(img, target=target, target_radius=radius, trail=trail, width=max(2, img.shape[0] // 200))
            if s.overlay:
                from uavrig.render.worker.overlay import draw_text

                draw_text(img, overlay_lines(tr, float(t)), font=r.text_font())
            row, col = divmod(i, self.cols)
            y, x0 = self.off_y + row * (self.th + self.gap), self.off_x + col * (self.tw + self.gap)
            vh = self.th - self.ch
            canvas[y : y + vh, x0 : x0 + self.tw] = img
            if self.charts:
                self.charts[i].draw(canvas[y + vh : y + self.th, x0 : x0 + self.tw], float(t))
        return canvas

    def close(self) -> None:
        """Free the GL contexts."""
        for r in self.renderers:
            r.close()
        self.renderers = []


def write_video(
    tracks: Sequence[Track], path: str | Path, *, fps: float, size: tuple[int, int], progress: bool,
    settings: RenderSettings | None = None, label: str | None = None,
) -> int:
    """Render and encode in this process (whose MuJoCo must have a headless GL backend: the render
    worker calls this). Returns the number of frames written. When interrupted or failing, the
    encoder is closed and the partial file removed.
    """
    import mediapy

    width, height = check_size(size)
    comp = Compositor(tracks, (width, height), settings)
    complete = False
    try:
        times = frame_times(comp.duration, fps)
        ensure_ffmpeg()
        bar = Progress(len(times), f"rendering {label or Path(path).name}", unit="frame", enabled=progress)
        with mediapy.VideoWriter(path, shape=(height, width), fps=fps, codec="h264", ffmpeg_args=X264_ARGS) as writer:
            for k, t in enumerate(times):
                writer.add_image(comp.frame(float(t)))
                bar.update(k + 1)
        complete = True
        bar.close()
        return len(times)
    finally:
        comp.close()
        if not complete:  # interrupted or failed: the writer has closed its encoder; leave no partial file
            Path(path).unlink(missing_ok=True)


def write_still(tracks: Sequence[Track], path: str | Path, *, t: float, size: tuple[int, int],
                settings: RenderSettings | None = None) -> None:
    """Write the frame at time ``t`` [s], composed as a video's, to an image file (format from the suffix)."""
    from PIL import Image

    comp = Compositor(tracks, (int(size[0]), int(size[1])), settings)
    try:
        Image.fromarray(comp.frame(float(t))).save(path, optimize=True)
    finally:
        comp.close()
