"""The render worker: ``python -m uavrig.render.worker.main JOB.json`` (started by uavrig.render.launch.run_worker).

It runs in its own process so that ``MUJOCO_GL`` (set by the parent in its environment) is in
place before MuJoCo is imported. Exit codes: 0 done; 3 (``BACKEND_FAILED``) the GL backend could
not start; 1 any other error. Errors are also written to the job's status file as JSON.

Job keys: ``kind`` ("video", "still" or "frames"), ``tracks`` (npz paths), ``status`` (path),
``settings`` (RenderSettings fields), ``progress``; for "video": ``out``, ``fps``, ``size`` [w, h];
for "still": ``out``, ``t``, ``size``; for "frames": ``texts`` (overlay lines per frame, or null). A
"frames" job renders each fine sample of its single track, plain (no target, trail or chart; the
camera frames the travel range unless ``focus`` gives a track to frame the working area of) and
writes ``frames.npz`` (frames (n, H, W, 3), load_px (n, 2)) next to the job.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import traceback
from pathlib import Path

from uavrig.errors import EXIT_INTERRUPTED, EXIT_OK
from uavrig.render.base import BACKEND_FAILED, WORKER_FAILED


def _fail(status: Path, message: str, code: int) -> int:
    status.write_text(json.dumps({"error": message}))
    return code


def _stop(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM from the parent: unwind like Ctrl-C (the encoder is closed, the file removed)


def main(argv: list[str]) -> int:
    """Run the job file ``argv[0]``; returns the exit code (130 when interrupted)."""
    signal.signal(signal.SIGTERM, _stop)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


def _main(argv: list[str]) -> int:
    job_path = Path(argv[0])
    job = json.loads(job_path.read_text())
    status = Path(job["status"])
    try:
        import mujoco  # noqa: F401  (MuJoCo reads MUJOCO_GL and loads its GL backend here)
    except Exception as exc:  # an invalid MUJOCO_GL raises RuntimeError, missing libOSMesa AttributeError
        why = f"importing mujoco failed: {type(exc).__name__}: {exc}"
        if os.environ.get("MUJOCO_GL", "").lower() == "osmesa" and "glGetError" in str(exc):
            why += " (PyOpenGL found no libOSMesa)"
        return _fail(status, why, BACKEND_FAILED)

    from uavrig.render.base import RenderBackendError, RenderSettings, Track

    try:
        settings = RenderSettings(**job.get("settings", {}))
        tracks = [Track.load(p) for p in job["tracks"]]
        if job["kind"] == "video":
            from uavrig.render.worker.writer import write_video

            n = write_video(
                tracks, job["out"], fps=job["fps"], size=tuple(job["size"]), progress=job.get("progress", False),
                settings=settings, label=job.get("label"),
            )
            status.write_text(json.dumps({"frames": n}))
        elif job["kind"] == "still":
            from uavrig.render.worker.writer import write_still

            write_still(tracks, job["out"], t=float(job["t"]), size=tuple(job["size"]), settings=settings)
            status.write_text(json.dumps({"frames": 1}))
        elif job["kind"] == "frames":
            import numpy as np

            from uavrig.render.worker.scene import RigRenderer

            track = tracks[0]
            texts = job.get("texts")
            box = None
            if job.get("focus") is not None:
                focus = tracks[int(job["focus"])]
                probe = RigRenderer(track.params, settings, gl=False)
                box = probe.work_box([focus.x], [focus.reference])
            with RigRenderer(track.params, settings, box=box) as r:
                frames = np.stack(
                    [
                        r.render(x, reference=track.reference[i], text=texts[i] if texts else ())
                        for i, x in enumerate(track.x)
                    ]
                )
                load_px = np.stack([r.load_pixel(x) for x in track.x])
            np.savez(job_path.parent / "frames.npz", frames=frames, load_px=load_px)
            status.write_text(json.dumps({"frames": len(frames)}))
        else:
            return _fail(status, f"unknown job kind {job['kind']!r}", 1)
    except RenderBackendError as exc:  # no GL context: raised by the first RigRenderer, before any output
        return _fail(status, str(exc), BACKEND_FAILED)
    except ValueError as exc:  # a bad setting or input (camera name, size, track): the message says which
        return _fail(status, str(exc), WORKER_FAILED)
    except Exception as exc:  # reported to the parent, which raises it with this text
        return _fail(status, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}", WORKER_FAILED)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
