"""What both sides of rendering share: the settings, the errors, and :class:`Track` (what a frame is
drawn from), with the geometry of the view and the layout of tiles.

Rendering runs in two processes (see docs/rendering.md): the caller's (:mod:`uavrig.render.frames` and
:mod:`uavrig.render.video`, the public API; :mod:`uavrig.render.launch` starts the worker) and the render
worker (:mod:`uavrig.render.worker.main` with :mod:`uavrig.render.worker.scene`, :mod:`uavrig.render.worker.overlay`
and :mod:`uavrig.render.worker.writer`). This module is imported by both and imports neither; it needs only
numpy.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.errors import OutputError

BACKEND_FAILED = 3
"""Exit code of the worker when its GL backend cannot start."""
WORKER_FAILED = 1
"""Exit code of the worker when its job failed otherwise (a bad setting, an error it reports)."""

# The box [m] in the camera's view plane that must stay in the picture, beyond the travel range.
_RAIL_TOP = 1.35  # rail (models/rig.xml: z = 1.25, half height 0.02) plus margin
PROP_RADIUS = 0.127
_MARGIN = 0.08
LOAD_RADIUS = 0.05
_MAX_SWING = 0.6  # [rad] largest pendulum swing kept in the picture

#: How a fixed camera is framed: "work" the area the run uses (its motion and its reference targets),
#: "travel" the rig's whole travel range.
FRAMINGS: tuple[str, ...] = ("work", "travel")


class RenderError(OutputError, RuntimeError):
    """Rendering failed (the message says why)."""


class RenderBackendError(RenderError):
    """No OpenGL backend could start for offscreen rendering (the message says what to install)."""


@dataclass(frozen=True)
class RenderSettings:
    """How frames are rendered.

    The defaults are the fast ones (see docs/rendering.md): no anti-aliasing, no shadows and no
    floor reflection. MuJoCo's own defaults (4x anti-aliasing, shadows) are 5-10x slower under
    software GL.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        camera: Name of a camera in models/scene.xml ("front" looks at the rig from the front;
            "close" follows the trolley).
        framing: For a fixed camera with ``fit``: "work" (default) frames the area the run uses (the
            trolley's, quadrotor's and load's motion and the reference targets, plus a margin);
            "travel" the whole travel range.
        fit: Move the camera along its view axis so that the framed box fits the image's aspect.
        antialias: Multisamples of the offscreen buffer (MuJoCo's ``offsamples``; 0 = off).
        shadows: Render shadows.
        reflection: Render the floor's reflection.
        skybox: Render the skybox (else the background is black).
        overlay: Draw the text overlay (time, controller, preset, scenario).
        target: Mark the reference target (a ring with a cross) in videos and stills.
        trail: Seconds of the load's recent path drawn behind it (0: none).
        plots: A strip chart of x, y and phi under the view (the whole run, a cursor at the frame's time).

    """

    width: int = 640
    height: int = 480
    camera: str = "front"
    framing: str = "work"
    fit: bool = True
    antialias: int = 0
    shadows: bool = False
    reflection: bool = False
    skybox: bool = True
    overlay: bool = True
    target: bool = True
    trail: float = 1.5
    plots: bool = False

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 8192:
                raise ValueError(f"render {name} must be an integer in 16..8192 px, got {v!r}")
        if isinstance(self.antialias, bool) or not isinstance(self.antialias, int) or self.antialias < 0:
            raise ValueError(f"render antialias must be a non-negative integer, got {self.antialias!r}")
        if self.framing not in FRAMINGS:
            raise ValueError(f"render framing must be one of {list(FRAMINGS)}, got {self.framing!r}")
        trail = self.trail
        if isinstance(trail, bool) or not isinstance(trail, (int, float)) or not 0 <= trail <= 60:
            raise ValueError(f"render trail must be a number of seconds in 0..60, got {trail!r}")


@dataclass(frozen=True, eq=False)
class Track:
    """What rendering needs from one run: its fine state trajectory, its reference and its labels.

    Attributes:
        t: Times [s] of the fine states, shape (F,), increasing.
        x: True states at ``t``, shape (F, 8) (thesis order, phi absolute).
        t_ref: Sample times [s] of the reference, shape (K,), increasing.
        reference: Reference [x_ref, y_ref] of the trolley at ``t_ref`` [m], shape (K, 2); held
            constant between samples.
        label: Short name shown in the overlay (e.g. "nmpc / default").
        title: Scenario name shown in the overlay.
        params: Rig parameters (``Params.to_dict()``) the run used; geometry follows them.

    """

    t: np.ndarray
    x: np.ndarray
    t_ref: np.ndarray
    reference: np.ndarray
    label: str = ""
    title: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        x = np.asarray(self.x, dtype=float)
        t_ref = np.asarray(self.t_ref, dtype=float).reshape(-1)
        ref = np.asarray(self.reference, dtype=float)
        if t.size < 1 or x.shape != (t.size, 8):
            raise ValueError(f"track states must have shape (F, 8) matching t (F,), got x {x.shape}, t {t.shape}")
        if np.any(np.diff(t) < 0):
            raise ValueError("track times t must be increasing")
        if ref.shape != (t_ref.size, 2) or t_ref.size < 1:
            raise ValueError(f"track reference must have shape (K, 2) matching t_ref (K,), got {ref.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "t_ref", t_ref)
        object.__setattr__(self, "reference", ref)
        object.__setattr__(self, "params", dict(self.params))

    @property
    def duration(self) -> float:
        """Last fine time [s]."""
        return float(self.t[-1])

    def state_at(self, times: np.ndarray) -> np.ndarray:
        """States at ``times`` (n,), linearly interpolated, held beyond the ends: shape (n, 8)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        return np.stack([np.interp(times, self.t, self.x[:, i]) for i in range(8)], axis=1)

    def reference_at(self, times: np.ndarray) -> np.ndarray:
        """Reference at ``times`` (n,) (zero-order hold of the samples): shape (n, 2)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        idx = np.clip(np.searchsorted(self.t_ref, times, side="right") - 1, 0, self.t_ref.size - 1)
        return self.reference[idx]

    @classmethod
    def from_result(cls, result: Any, *, label: str | None = None) -> Track:
        """The track of a ``RunResult`` (its ``t_fine``/``x_fine``, ``t``/``reference``, ``meta``)."""
        meta = dict(getattr(result, "meta", {}) or {})
        if label is None:
            label = run_label(meta)
        t_fine = getattr(result, "t_fine", None)
        x_fine = getattr(result, "x_fine", None)
        ref_fine = getattr(result, "reference_fine", None)
        if t_fine is None or x_fine is None or np.size(t_fine) == 0:
            t_fine, x_fine, ref_fine = result.t, result.x, None
        if ref_fine is not None and np.shape(ref_fine) == (np.size(t_fine), 2):
            t_ref, reference = t_fine, ref_fine
        else:
            t_ref, reference = result.t, result.reference
        # A diverged run may end in non-finite states: draw it up to its last finite one.
        finite = np.all(np.isfinite(np.asarray(x_fine, dtype=float)), axis=1)
        if not np.all(finite):
            n_ok = max(int(np.argmin(finite)), 1)
            t_fine, x_fine = np.asarray(t_fine)[:n_ok], np.nan_to_num(np.asarray(x_fine, dtype=float)[:n_ok])
        return cls(
            t=t_fine,
            x=x_fine,
            t_ref=t_ref,
            reference=reference,
            label=label,
            title=str(meta.get("scenario", "")),
            params=dict(meta.get("params") or {}),
        )

    def save(self, path: str | Path) -> Path:
        """Write the track to an npz file."""
        path = Path(path)
        meta = json.dumps({"label": self.label, "title": self.title, "params": self.params})
        np.savez(path, t=self.t, x=self.x, t_ref=self.t_ref, reference=self.reference, meta=np.array(meta))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Track:
        """Read a track written by :meth:`save`."""
        with np.load(path) as f:
            meta = json.loads(str(f["meta"]))
            return cls(t=f["t"], x=f["x"], t_ref=f["t_ref"], reference=f["reference"], **meta)


def ffmpeg_exe() -> str:
    """The ffmpeg the videos are written and read with: the one on PATH, else the imageio-ffmpeg wheel's."""
    import shutil

    exe = shutil.which("ffmpeg")
    if exe is None:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    return exe


def run_label(meta: Mapping[str, Any]) -> str:
    """"controller / preset" from a run's meta (what the overlay and the tiles show)."""
    ctrl = str(meta.get("controller", "") or "")
    preset = meta.get("preset")
    return f"{ctrl} / {preset}" if ctrl and preset else ctrl


def view_box(p: Any) -> tuple[float, float, float, float]:
    """World box (x_min, x_max, z_min, z_max) [m] that the camera keeps in view for parameters ``p``:
    the rail, the whole travel range with the propellers, and the load swinging up to 0.6 rad.
    """
    half_w = max(1.3, p.travel + max(p.a1 + PROP_RADIUS, p.l * math.sin(_MAX_SWING) + LOAD_RADIUS))
    z_min = -(p.travel + max(p.a2, p.a3) + p.l + LOAD_RADIUS)
    return (-half_w - _MARGIN, half_w + _MARGIN, z_min - _MARGIN, _RAIL_TOP + _MARGIN)


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame times [s] for real-time playback: k / fps for k = 0 .. floor(duration * fps), shape (n,)."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    n = int(math.floor(duration * fps + 1e-9)) + 1
    return np.arange(n) / float(fps)


def overlay_lines(track: Track, t: float) -> list[str]:
    """The overlay text of ``track`` at time ``t`` [s]: time, controller / preset, scenario."""
    lines = [f"t = {t:5.2f} s"]
    if track.label:
        lines.append(track.label)
    if track.title:
        lines.append(track.title)
    return lines


def check_size(size: Sequence[int]) -> tuple[int, int]:
    """(width, height) of a video, checked: even numbers of at least 16 px (H.264)."""
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"video size must be (width, height), got {size!r}") from exc
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise ValueError(f"video size must be even numbers of at least 16 px (H.264), got {width}x{height}")
    return width, height


def tile_layout(n: int, size: tuple[int, int], box_aspect: float) -> tuple[int, int]:
    """(rows, cols) for ``n`` tiles in a frame of ``size`` (w, h) that shows the rig's view box
    (aspect width/height ``box_aspect``) largest.
    """
    width, height = size
    best, best_scale = (1, n), -1.0
    for rows in range(1, n + 1):
        cols = math.ceil(n / rows)
        tw, th = width // cols, height // rows
        scale = min(th, tw / box_aspect)
        if scale > best_scale + 1e-9:
            best, best_scale = (rows, cols), scale
    return best
