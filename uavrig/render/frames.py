"""Offscreen rendering of the rig, without a display: the public API for stills and frames (videos
are in :mod:`uavrig.render.video`).

Rendering runs in a separate worker process, started with ``MUJOCO_GL`` set before anything imports
MuJoCo (the simulation imports MuJoCo with no GL at all): see :mod:`uavrig.render.launch` for the
launcher and the backends tried, and docs/rendering.md. The modules are split by process:

* this process: :mod:`uavrig.render.frames` and :mod:`uavrig.render.video` (public API, output checks),
  :mod:`uavrig.render.launch` (starting the worker), :mod:`uavrig.render.base` (settings, errors,
  :class:`Track`, shared by both sides);
* the worker: :mod:`uavrig.render.worker.main` (entry), :mod:`uavrig.render.worker.scene` (``RigRenderer``,
  the camera), :mod:`uavrig.render.worker.overlay` (text, target, trail, strip chart),
  :mod:`uavrig.render.worker.writer` (tiles, encoding).

No module of one side imports the other side's modules. This module imports only numpy at import
time.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.files import OutputPathError
from uavrig.render.base import (
    BACKEND_FAILED,
    FRAMINGS,
    RenderBackendError,
    RenderError,
    RenderSettings,
    Track,
    frame_times,
    overlay_lines,
    run_label,
    view_box,
)
from uavrig.render.launch import backend_candidates, run_worker

__all__ = [
    "BACKEND_FAILED", "FRAMINGS", "OutputPathError", "RenderBackendError", "RenderError", "RenderSettings", "Track",
    "backend_candidates", "frame_times", "overlay_lines", "render_run_frame", "render_states", "run_label",
    "run_worker", "view_box",
]


def render_states(
    states: np.ndarray,
    *,
    params: Any = None,
    references: np.ndarray | None = None,
    texts: Sequence[Sequence[str]] | None = None,
    settings: RenderSettings | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Render the rig at each state, plain (in the render worker; the camera frames the travel range).

    Args:
        states: States, shape (n, 8).
        params: Rig parameters (``Params`` or dict); defaults when None.
        references: Ghost-marker positions [x_ref, y_ref], shape (n, 2); at the state's trolley when None.
        texts: Overlay lines per frame (n sequences of strings); none when None.
        settings: Image size and quality.

    Returns:
        frames (n, H, W, 3) uint8 and the load's pixel position (column, row) in each frame, (n, 2).

    """
    from uavrig.params import Params

    states = np.atleast_2d(np.asarray(states, dtype=float))
    n = states.shape[0]
    refs = states[:, :2] if references is None else np.asarray(references, dtype=float).reshape(n, 2)
    pdict = params.to_dict() if isinstance(params, Params) else dict(params or {})
    track = Track(t=np.arange(n, dtype=float), x=states, t_ref=np.arange(n, dtype=float), reference=refs, params=pdict)
    job = {
        "kind": "frames",
        "settings": asdict(settings or RenderSettings()),
        "texts": [list(t) for t in texts] if texts is not None else None,
        "progress": False,
    }
    workdir = run_worker(job, [track])
    try:
        with np.load(workdir / "frames.npz") as f:
            return f["frames"], f["load_px"]
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def render_run_frame(
    result: Any, path: str | Path, *, t: float = 0.0, size: tuple[int, int] = (640, 480),
    settings: RenderSettings | None = None,
) -> Path:
    """Write one frame of a run (``RunResult`` or :class:`Track`) at time ``t`` [s] as an image (PNG,
    JPEG, ... from the suffix), composed as the video's frame at ``t`` (framing, target, trail,
    overlay and, with ``settings.plots``, the strip chart). A single frame is cheap, so the default
    quality is higher than a video's: 4x anti-aliasing. The file is written atomically.

    Args:
        result: The run.
        path: Output image file; its folder is created.
        t: Time of the frame [s], from 0 to the run's end.
        size: (width, height) [px].
        settings: Quality settings (their size is replaced by ``size``).

    Raises:
        ValueError: ``t`` outside the run.

    """
    from uavrig.files import atomic_file, check_writable

    path = check_writable(path, kinds="image")
    track = result if isinstance(result, Track) else Track.from_result(result)
    if not 0.0 <= t <= track.duration + 1e-9:
        raise ValueError(f"time {t:g} s is outside the run (0 to {track.duration:g} s)")
    s = replace(settings or RenderSettings(antialias=4), width=int(size[0]), height=int(size[1]))
    with atomic_file(path) as tmp:
        job = {"kind": "still", "settings": asdict(s), "out": str(tmp.resolve()), "t": float(t),
               "size": [int(size[0]), int(size[1])], "progress": False}
        shutil.rmtree(run_worker(job, [track]), ignore_errors=True)
    return path
