"""What is drawn over and under the rig's view in the render worker: the text overlay, the reference
target, the load's recent path (a trail) and the strip chart of x, y and phi.

Only the regions that change go through PIL, so these cost a few hundred microseconds per frame; the
strip chart's traces are drawn once per video with Matplotlib (a cursor moves over them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavrig.render.base import Track

#: Colours (RGB) of the drawn marks, and of the strip chart's traces (x, y, phi).
TARGET_COLOUR = (60, 240, 120)
TRAIL_COLOUR = (255, 140, 60)
CHART_BACKGROUND = (24, 26, 30)
CHART_COLOURS = ("#4fa3ff", "#ff6b5a", "#ffd24a")


def overlay_font_size(height: int, width: int) -> int:
    """Overlay text size [px] for a frame of ``height`` x ``width``: 14 px at least (narrow tiles)."""
    return max(14, int(min(height, width * 0.75)) // 28)


def font_for(height: int, width: int, *, scale: float = 1.0) -> Any:
    """PIL's default font at the overlay size for a frame of ``height`` x ``width`` (times ``scale``)."""
    from PIL import ImageFont

    size = max(10, int(overlay_font_size(height, width) * scale))
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: fixed-size bitmap font
        return ImageFont.load_default()


def draw_text(img: np.ndarray, lines: Sequence[str], *, font: Any = None) -> np.ndarray:
    """Draw text lines in the top-left corner of a frame (H, W, 3) uint8, on a dark translucent box.

    Only the box's region goes through PIL (a few hundred microseconds per frame). Returns ``img``,
    changed in place.
    """
    from PIL import Image, ImageDraw

    font = font or font_for(img.shape[0], img.shape[1])
    text = "\n".join(lines)
    pad = max(3, img.shape[0] // 120)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=font, spacing=pad)
    bw = min(img.shape[1], int(x1) + 3 * pad)
    bh = min(img.shape[0], int(y1) + 3 * pad)
    region = np.ascontiguousarray(img[:bh, :bw])
    # Darken the box (alpha 0.55 over black), then draw the text on it.
    region = (region.astype(np.uint16) * 115 // 255).astype(np.uint8)
    im = Image.fromarray(region)
    ImageDraw.Draw(im).multiline_text((2 * pad, 2 * pad), text, font=font, fill=(255, 255, 255), spacing=pad)
    img[:bh, :bw] = np.asarray(im)
    return img


def _region(img: np.ndarray, pts: np.ndarray, pad: int) -> tuple[int, int, int, int] | None:
    h, w = img.shape[:2]
    x0, y0 = np.floor(pts.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(pts.max(axis=0)).astype(int) + pad
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None


def draw_marks(img: np.ndarray, *, target: np.ndarray | None = None, target_radius: float = 12.0,
               trail: np.ndarray | None = None, width: int = 2) -> np.ndarray:
    """Draw the reference target (a ring with a cross, at pixel ``target`` (2,)) and the load's trail
    (pixel points (n, 2), oldest first, fading in) on a frame (H, W, 3) uint8, in place; returns it.
    """
    from PIL import Image, ImageDraw

    groups = [p for p in (None if target is None else np.asarray(target, float).reshape(1, 2),
                          None if trail is None or len(trail) < 2 else np.asarray(trail, float)) if p is not None]
    if not groups:
        return img
    box = _region(img, np.concatenate(groups), int(target_radius) + 2 * width + 2)
    if box is None:
        return img
    x0, y0, x1, y1 = box
    im = Image.fromarray(np.ascontiguousarray(img[y0:y1, x0:x1]))
    draw = ImageDraw.Draw(im)
    if trail is not None and len(trail) >= 2:
        pts = np.asarray(trail, float) - [x0, y0]
        n = len(pts) - 1
        for i in range(n):
            a = 0.3 + 0.7 * (i + 1) / n  # oldest faint, newest bright (blended towards the colour)
            colour = tuple(int(a * c + (1 - a) * 60) for c in TRAIL_COLOUR)
            draw.line([tuple(pts[i]), tuple(pts[i + 1])], fill=colour, width=width)
    if target is not None:
        cx, cy = float(target[0]) - x0, float(target[1]) - y0
        r = target_radius
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], outline=TARGET_COLOUR, width=width)
        arm = 1.6 * r
        draw.line([(cx - arm, cy), (cx - 0.45 * r, cy)], fill=TARGET_COLOUR, width=width)
        draw.line([(cx + 0.45 * r, cy), (cx + arm, cy)], fill=TARGET_COLOUR, width=width)
        draw.line([(cx, cy - arm), (cx, cy - 0.45 * r)], fill=TARGET_COLOUR, width=width)
        draw.line([(cx, cy + 0.45 * r), (cx, cy + arm)], fill=TARGET_COLOUR, width=width)
    img[y0:y1, x0:x1] = np.asarray(im)
    return img


class StripChart:
    """A strip chart of a run's x, y (reference dashed) and phi over the whole run, drawn once, with a
    cursor at the frame's time: the panel under the rig's view.

    Args:
        track: The run.
        width: Panel width [px].
        height: Panel height [px].
        duration: Time axis length [s] (the longest run of a tiled video, so that cursors move in step).

    """

    def __init__(self, track: Track, width: int, height: int, duration: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        dpi = 100.0
        fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=np.array(CHART_BACKGROUND) / 255)
        canvas = FigureCanvasAgg(fig)
        fs = max(6.0, min(11.0, height / 16))
        ax = fig.add_axes((0.075 if width > 500 else 0.13, 0.2, 0.9 if width > 500 else 0.84, 0.72))
        ax.set_facecolor(np.array(CHART_BACKGROUND) / 255 * 1.25)
        t, x = track.t, track.x
        tr = np.append(track.t_ref, max(duration, track.t_ref[-1]))
        ref = np.vstack([track.reference, track.reference[-1:]])
        names = ("x [m]", "y [m]", "φ [rad]")
        for j, (col, name) in enumerate(zip((0, 1, 3), names, strict=True)):
            ax.plot(t, x[:, col], color=CHART_COLOURS[j], lw=1.3, label=name)
            if j < 2:
                ax.step(tr, ref[:, j], where="post", color=CHART_COLOURS[j], lw=0.9, ls="--", alpha=0.8)
        ax.set_xlim(0.0, max(duration, 1e-6))
        ax.tick_params(colors="0.8", labelsize=fs, length=2, pad=1)
        for side in ax.spines.values():
            side.set_color("0.5")
        ax.grid(True, alpha=0.2)
        ax.set_xlabel("t [s]", color="0.8", fontsize=fs, labelpad=0)
        ax.legend(loc="lower right", fontsize=fs, ncol=3, frameon=False, labelcolor="0.9", handlelength=1.2,
                  borderaxespad=0.1, columnspacing=0.8)
        canvas.draw()
        self.background = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        (c0, _), (c1, _) = ax.transData.transform([(0.0, 0.0), (max(duration, 1e-6), 0.0)])
        bbox = ax.get_window_extent()
        self._c0, self._c1 = float(c0), float(c1)
        self._rows = (int(height - bbox.y1), int(height - bbox.y0))  # image rows of the axes (top, bottom)
        self.duration = max(duration, 1e-6)
        self.height, self.width = self.background.shape[:2]

    def column(self, t: float) -> int:
        """Pixel column of time ``t`` [s] (clipped to the axes)."""
        c = self._c0 + (self._c1 - self._c0) * min(max(t / self.duration, 0.0), 1.0)
        return int(round(c))

    def draw(self, out: np.ndarray, t: float) -> np.ndarray:
        """Write the chart with its cursor at ``t`` into ``out`` (height, width, 3); returns ``out``."""
        out[:] = self.background
        c = self.column(t)
        top, bottom = self._rows
        out[top:bottom, max(c - 1, 0) : c + 1] = (235, 235, 235)
        return out
