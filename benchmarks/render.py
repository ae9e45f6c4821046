"""Rendering speed: 10 s of scenario 3 at 30 fps (301 frames), 640x480, for several settings.

    MUJOCO_GL=egl .venv/bin/python benchmarks/render.py [--controller lqr] [--seconds 10] [--repeat 3] [--stride 3]

Prints frames/s per setting and the ratio to the default (uavrig's fast settings), measured in the
same process; the settings take turns in rounds (each round renders every setting once over the same
frames) and the best round counts, so a busy machine slows all settings alike; then the end-to-end
time of `render_run_video` (worker start, rendering and H.264 encoding) of all 301 frames at
640x480 and at the default video size 1280x720.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import numpy as np  # noqa: E402

from uavrig.render.base import RenderSettings, Track, frame_times, overlay_lines  # noqa: E402
from uavrig.render.worker.scene import RigRenderer  # noqa: E402

SETTINGS: list[tuple[str, RenderSettings]] = [
    ("uavrig default (no AA, no shadows, no reflection)", RenderSettings()),
    ("default, no overlay", RenderSettings(overlay=False)),
    ("+ shadows", RenderSettings(shadows=True)),
    ("+ floor reflection", RenderSettings(reflection=True)),
    ("+ 4x anti-aliasing", RenderSettings(antialias=4)),
    ("MuJoCo defaults (4x AA, shadows, reflection)", RenderSettings(antialias=4, shadows=True, reflection=True)),
    ("default at 1280x720", RenderSettings(width=1280, height=720)),
]


def measure(renderer: RigRenderer, track: Track, times: np.ndarray) -> float:
    """Frames per second of rendering (state interpolation, scene update, GL render, read-back, overlay)."""
    t0 = time.perf_counter()
    states, refs = track.state_at(times), track.reference_at(times)
    for k, t in enumerate(times):
        renderer.render(states[k], reference=refs[k], text=overlay_lines(track, float(t)))
    return len(times) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="lqr")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3, help="rounds; the best round per setting counts")
    ap.add_argument("--stride", type=int, default=3, help="per-setting table: every n-th frame of the 301")
    ap.add_argument("--no-video", action="store_true", help="skip the end-to-end video timing")
    args = ap.parse_args()

    from uavrig.sim import run

    result = run("scenario3", args.controller)
    track = Track.from_result(result)
    times = frame_times(args.seconds, 30)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"MUJOCO_GL={os.environ['MUJOCO_GL']}; scenario3 with {args.controller}, first {args.seconds:g} s at "
          f"30 fps = {len(times)} frames (table: every {args.stride}. frame); best of {args.repeat} rounds; "
          f"load average {load:.1f} on {os.cpu_count()} CPUs")
    renderers = [RigRenderer(track.params, st) for _, st in SETTINGS]
    for r in renderers:
        r.render(track.x[0])  # context warm-up
    best = [0.0] * len(SETTINGS)
    for _ in range(args.repeat):
        for i, r in enumerate(renderers):
            best[i] = max(best[i], measure(r, track, times[:: args.stride]))
    for r in renderers:
        r.close()
    rows = [(label, st, fps) for (label, st), fps in zip(SETTINGS, best, strict=True)]
    base = rows[0][2]
    print(f"| setting | size | frames/s | ratio to default | time for {len(times)} frames [s] |")
    print("|---|---|---|---|---|")
    for label, s, fps in rows:
        print(f"| {label} | {s.width}x{s.height} | {fps:.1f} | {fps / base:.2f} | {len(times) / fps:.1f} |")

    if not args.no_video:
        import tempfile
        from pathlib import Path

        from uavrig.render.video import render_tracks_video

        short = Track(t=track.t[track.t <= args.seconds + 1e-9], x=track.x[track.t <= args.seconds + 1e-9],
                      t_ref=track.t_ref, reference=track.reference, label=track.label, title=track.title,
                      params=track.params)
        print()
        print("| video (render_run_video: worker, render, H.264 encode) | size | wall time [s] | frames/s |")
        print("|---|---|---|---|")
        with tempfile.TemporaryDirectory() as tmp:
            for size in ((640, 480), (1280, 720)):
                t0 = time.perf_counter()
                render_tracks_video([short], Path(tmp) / "v.mp4", fps=30, size=size, progress=False)
                dt = time.perf_counter() - t0
                print(f"| {args.seconds:g} s of scenario3 | {size[0]}x{size[1]} | {dt:.1f} | {len(times) / dt:.1f} |")


if __name__ == "__main__":
    main()
