"""Videos of saved runs: H.264 MP4 at real-time playback speed, one run or several side by side.

Frame k shows the state at t = k / fps (interpolated from the run's fine trajectory), so a video of
a 10 s run at 30 fps has 301 frames and plays for 10 s. This is the caller's side; frames are
composed and encoded in the render worker (:mod:`uavrig.render.worker.writer`, see :mod:`uavrig.render.frames`)
with mediapy; no ffmpeg on PATH is needed: the binary of the imageio-ffmpeg wheel is used then.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.files import atomic_file, atomic_write_text, check_writable, writable_output
from uavrig.render.base import RenderSettings, Track, check_size, tile_layout
from uavrig.render.launch import run_worker

__all__ = [
    "DEFAULT_FPS", "DEFAULT_SIZE", "FPS_RANGE", "parse_fps", "parse_size", "read_video", "render_compare_video",
    "render_run_video", "render_tracks_video", "tile_layout", "video_fingerprint", "video_is_current",
    "writable_output",
]

DEFAULT_FPS = 30
DEFAULT_SIZE = (1280, 720)


def render_run_video(
    result: Any, path: str | Path, *, fps: float = DEFAULT_FPS, size: tuple[int, int] = DEFAULT_SIZE,
    progress: bool = True, settings: RenderSettings | None = None,
) -> Path:
    """Render a run (``uavrig.results.run.RunResult``) to an H.264 MP4 at real-time speed.

    Args:
        result: The run; its ``t_fine``/``x_fine``, ``t``/``reference`` and ``meta`` are used.
        path: Output file (.mp4); its folder is created.
        fps: Frames per second.
        size: (width, height) [px], both even.
        progress: Show a progress bar when stderr is a terminal.
        settings: Render quality (anti-aliasing, shadows, ...); the fast defaults when None.

    Returns:
        The path written.

    Raises:
        uavrig.render.frames.RenderBackendError: no GL backend could start (the message says what to install).

    """
    stamp = video_fingerprint([result], fps=fps, size=size, settings=settings)
    return render_tracks_video([Track.from_result(result)], path, fps=fps, size=size, progress=progress,
                               settings=settings, stamp=stamp)


def render_compare_video(
    results: Sequence[Any], path: str | Path, *, labels: Sequence[str] | None = None, fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE, progress: bool = True, settings: RenderSettings | None = None,
) -> Path:
    """Render several runs side by side (one labelled tile each, in sync) to one MP4.

    Args:
        results: The runs (``RunResult``), usually the same scenario with different controllers.
        path: Output file (.mp4).
        labels: Tile labels (default: "controller / preset" from each run's meta).
        fps: Frames per second.
        size: (width, height) of the whole video [px], both even.
        progress: Show a progress bar when stderr is a terminal.
        settings: Render quality; the fast defaults when None.

    Returns:
        The path written.

    """
    if labels is not None and len(labels) != len(results):
        raise ValueError(f"got {len(labels)} labels for {len(results)} runs")
    tracks = [Track.from_result(r, label=None if labels is None else labels[i]) for i, r in enumerate(results)]
    stamp = video_fingerprint(results, fps=fps, size=size, settings=settings, labels=labels)
    return render_tracks_video(tracks, path, fps=fps, size=size, progress=progress, settings=settings, stamp=stamp)


def render_tracks_video(
    tracks: Sequence[Track], path: str | Path, *, fps: float = DEFAULT_FPS, size: tuple[int, int] = DEFAULT_SIZE,
    progress: bool = True, settings: RenderSettings | None = None, stamp: str | None = None,
) -> Path:
    """Render tracks (tiled when several) to an MP4 in the render worker; see :func:`render_run_video`.

    ``settings`` sets the quality (anti-aliasing, shadows, ...); its size is replaced by the tiles'.
    The file is written under a temporary name and renamed when complete: when rendering fails or is
    interrupted (Ctrl-C), nothing is left under ``path``. ``stamp`` (a :func:`video_fingerprint`) is
    recorded beside the video for :func:`video_is_current`.
    """
    if not tracks:
        raise ValueError("no runs to render")
    width, height = check_size(size)
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    path = check_writable(path, kinds="video")
    with atomic_file(path) as tmp:
        job = {
            "kind": "video",
            "out": str(tmp.resolve()),
            "fps": float(fps),
            "size": [width, height],
            "progress": bool(progress),
            "label": path.name,  # the bar names the file the user asked for, not the temporary one
            "settings": asdict(settings or RenderSettings()),
        }
        workdir = run_worker(job, tracks)
        shutil.rmtree(workdir, ignore_errors=True)
    _write_stamp(path, stamp)
    return path


# -- reuse of a rendered video -----------------------------------------------------------------------
#: What renders a video: the parent's side and the worker process's (a change elsewhere re-renders nothing).
VIDEO_MODULES: tuple[str, ...] = ("uavrig.render.video", "uavrig.render.worker.main")


def video_fingerprint(
    results: Sequence[Any], *, fps: float, size: tuple[int, int], settings: RenderSettings | None = None,
    labels: Sequence[str] | None = None,
) -> str | None:
    """Fingerprint of everything that decides a video of ``results``: each run's fingerprint (its
    ``meta["fingerprint"]``, see :mod:`uavrig.results.provenance`), the labels, frame rate, size, render
    settings and uavrig's code. None when a run has no fingerprint (then the video is never reused).
    """
    from uavrig.results import provenance

    fps_list = [dict(getattr(r, "meta", {}) or {}).get("fingerprint") for r in results]
    if not fps_list or not all(isinstance(f, str) and f for f in fps_list):
        return None
    return provenance.digest({
        "runs": fps_list, "labels": list(labels) if labels is not None else None, "fps": float(fps),
        "size": [int(v) for v in size], "settings": asdict(settings or RenderSettings()),
        "uavrig_source": provenance.source_digest(VIDEO_MODULES), "libraries": provenance.library_versions(),
    })


def _stamp_path(path: Path) -> Path:
    return path.parent / f".{path.name}.inputs.json"


def _write_stamp(path: Path, stamp: str | None) -> None:
    side = _stamp_path(path)
    if stamp is None:
        side.unlink(missing_ok=True)
        return
    st = path.stat()
    atomic_write_text(side, json.dumps({"fingerprint": stamp, "bytes": st.st_size, "mtime_ns": st.st_mtime_ns}))


def video_is_current(path: str | Path, stamp: str | None) -> bool:
    """True when ``path`` is a video rendered (by this module) from inputs with fingerprint ``stamp``
    and not changed since; False when ``stamp`` is None.
    """
    path = Path(path)
    if stamp is None or not path.is_file():
        return False
    try:
        rec = json.loads(_stamp_path(path).read_text())
        st = path.stat()
    except (OSError, ValueError):
        return False
    return (isinstance(rec, dict) and rec.get("fingerprint") == stamp and rec.get("bytes") == st.st_size
            and rec.get("mtime_ns") == st.st_mtime_ns)


def parse_size(text: str) -> tuple[int, int]:
    """'1280x720' -> (1280, 720), checked like the video size (even, at least 16 px)."""
    try:
        w, h = text.strip().lower().split("x")
        return check_size((int(w), int(h)))
    except ValueError as exc:
        raise ValueError(f"size must look like 1280x720 (even width and height, at least 16 px), got '{text}'") from exc


#: Accepted video frame rates (inclusive).
FPS_RANGE: tuple[float, float] = (1.0, 240.0)


def parse_fps(text: str) -> float:
    """'30' -> 30.0, a frame rate in :data:`FPS_RANGE` (ValueError naming the range otherwise)."""
    lo, hi = FPS_RANGE
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not lo <= v <= hi:
        raise ValueError(f"fps must be a number from {lo:g} to {hi:g}, got '{text}'")
    return v


def read_video(path: str | Path) -> tuple[np.ndarray, float]:
    """Decode a video with the ffmpeg the writer uses: frames (n, H, W, 3) uint8 and the stream's fps.

    Raises:
        OSError: a file ffmpeg cannot read, or one without a video stream.

    """
    import re
    import subprocess

    from uavrig.render.base import ffmpeg_exe

    exe, name = ffmpeg_exe(), str(path)
    head = subprocess.run([exe, "-hide_banner", "-nostdin", "-i", name], capture_output=True, text=True,
                          check=False).stderr  # no output file: ffmpeg prints the streams and exits 1
    stream = next((line for line in head.splitlines() if "Video:" in line), None)
    size = re.search(r"[ ,](\d{1,5})x(\d{1,5})[ ,\[]", stream or "")
    if stream is None or size is None:
        last = head.strip().splitlines()[-1] if head.strip() else "no output"
        raise OSError(f"{name}: no video stream ffmpeg can read ({last})")
    fps = re.search(r"(\d+(?:\.\d+)?) fps", stream)
    w, h = int(size.group(1)), int(size.group(2))
    raw = subprocess.run([exe, "-v", "error", "-nostdin", "-i", name, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=False)
    if raw.returncode != 0:
        raise OSError(f"{name}: ffmpeg could not decode it ({raw.stderr.decode(errors='replace').strip()[:200]})")
    frames = np.frombuffer(raw.stdout, dtype=np.uint8)
    n = frames.size // (w * h * 3)
    return frames[: n * w * h * 3].reshape(n, h, w, 3).copy(), float(fps.group(1)) if fps else 0.0

