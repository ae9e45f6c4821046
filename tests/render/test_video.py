"""Videos: H.264 files that decode with the expected frame count, size and rate; tiles for several runs."""

from __future__ import annotations

import numpy as np
import pytest

from uavrig.render.frames import Track
from uavrig.render.video import parse_size, read_video, render_run_video, render_tracks_video, tile_layout
from uavrig.results.run import RunResult


def _track(duration: float, label: str = "") -> Track:
    t = np.linspace(0.0, duration, int(duration * 100) + 1)
    x = np.zeros((t.size, 8))
    x[:, 0] = 0.5 * np.sin(t)
    x[:, 3] = 0.3 * np.sin(3 * t)
    return Track(t=t, x=x, t_ref=np.array([0.0]), reference=np.array([[0.5, 0.0]]), label=label, title="test")


def _result(duration: float, Ts: float = 0.05) -> RunResult:
    """A RunResult with every field filled (K samples at Ts, fine samples every 10 ms)."""
    t = np.arange(int(round(duration / Ts)) + 1) * Ts
    tf = np.linspace(0.0, duration, int(round(duration / 0.01)) + 1)
    xf = np.zeros((tf.size, 8))
    xf[:, 0] = 0.4 * (1 - np.cos(tf))
    k = t.size
    nan8 = np.full((k, 8), np.nan)
    return RunResult(
        t=t, x=np.zeros((k, 8)), y=np.zeros((k, 4)), x_hat=nan8, x_int=np.full((k, 2), np.nan),
        reference=np.tile([0.5, 0.0], (k, 1)), u_cmd=np.zeros((k, 2)), u_applied=np.zeros((k, 2)),
        motors=np.zeros((k, 2)), compute_time=np.zeros(k), status=np.array(["ok"] * k), saturated=np.zeros(k, bool),
        t_fine=tf, x_fine=xf, reference_fine=np.tile([0.5, 0.0], (tf.size, 1)),
        meta={"scenario": "test", "controller": "lqr", "preset": "default", "params": {}},
    )


def test_run_video_decodes_with_expected_frames_and_size(tmp_path):
    path = render_run_video(_result(1.0), tmp_path / "sub" / "run.mp4", fps=10, size=(160, 120), progress=False)
    frames, fps = read_video(path)
    # 1 s at 10 fps: frames at t = 0, 0.1, ..., 1.0 (real-time playback).
    assert frames.shape == (11, 120, 160, 3)
    assert fps == pytest.approx(10.0, abs=1e-6)  # the container stores the rate exactly
    # The trolley moves: first and last frames differ clearly (H.264 noise is a few levels at most).
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 50


def test_tiled_video_runs_in_sync(tmp_path):
    tracks = [_track(0.5, "a"), _track(0.8, "b")]
    path = render_tracks_video(tracks, tmp_path / "tiles.mp4", fps=10, size=(320, 120), progress=False)
    frames, _ = read_video(path)
    # The longest run sets the length (0.8 s -> 9 frames); the shorter one holds its last state.
    assert frames.shape == (9, 120, 320, 3)
    # Below the overlay (whose clock runs in both tiles): from t = 0.5 s the left tile ("a", 0.5 s
    # long) stands still while the right one ("b") still moves. Static H.264 blocks decode to the
    # same pixels (0 seen), so a mean change under 0.5 levels; the moving load and trolley change
    # some pixels by far more than 50 levels.
    f = frames.astype(int)
    for k in (6, 7, 8):
        assert np.abs(f[k, 40:, :156] - f[5, 40:, :156]).mean() < 0.5
        assert np.abs(f[k, 40:, 164:] - f[5, 40:, 164:]).max() > 50


def test_tile_layout_keeps_the_rig_large():
    assert tile_layout(1, (1280, 720), 0.9) == (1, 1)
    assert tile_layout(3, (1280, 720), 0.9) == (1, 3)
    assert tile_layout(4, (800, 800), 0.9) == (2, 2)


def test_size_is_checked():
    assert parse_size("1280x720") == (1280, 720)
    for bad in ("1280", "1281x720", "axb", "8x8"):
        with pytest.raises(ValueError, match="1280x720"):
            parse_size(bad)


def test_render_command_renders_a_saved_run(tmp_path, capsys):
    from uavrig.cli import main

    run_dir = _result(0.5).save(tmp_path / "run")
    video, png = tmp_path / "v.mp4", tmp_path / "f.png"
    argv = ["render", str(run_dir), "--video", str(video), "--png", str(png), "--at", "0.3",
            "--size", "160x120", "--fps", "10", "--no-progress"]
    assert main(argv) == 0
    frames, _ = read_video(video)
    assert frames.shape == (6, 120, 160, 3)  # 0.5 s at 10 fps
    from PIL import Image

    with Image.open(png) as im:
        assert im.size == (160, 120)
    assert main(["render", str(run_dir)]) == 2
    assert "--video" in capsys.readouterr().err


def test_a_diverged_run_is_drawn_up_to_its_last_finite_state():
    r = _result(1.0)
    r.x_fine[60:] = np.nan
    tr = Track.from_result(r)
    assert tr.x.shape == (60, 8) and np.all(np.isfinite(tr.x))
    assert tr.label == "lqr / default" and tr.title == "test"


def test_render_command_errors_are_one_line(tmp_path, capsys):
    """Missing, corrupt and unwritable paths end in one 'uavrig: error:' line and exit code 2."""
    from uavrig.cli import main

    run_dir = _result(0.2).save(tmp_path / "run")
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    for name in ("series.npz", "metrics.json", "meta.json"):
        (corrupt / name).write_bytes((run_dir / name).read_bytes()[:40])  # truncated files
    blocker = tmp_path / "file"
    blocker.write_text("")
    cases = [
        ([str(tmp_path / "missing"), "--video", str(tmp_path / "v.mp4")], "no such folder"),
        ([str(corrupt), "--video", str(tmp_path / "v.mp4")], "not a readable saved run"),
        ([str(run_dir), "--video", str(blocker / "v.mp4")], "cannot write the video"),
        ([str(run_dir), "--video", str(tmp_path)], "it is a folder"),
        ([str(run_dir), "--png", str(blocker / "f.png")], "cannot write the image"),
    ]
    for argv, expected in cases:
        assert main(["render", *argv, "--no-progress"]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("uavrig: error: ") and expected in err and "\n" not in err, (argv, err)


def test_render_command_without_gl_says_what_to_install(tmp_path, capsys, monkeypatch):
    from uavrig.cli import main
    from uavrig.render import launch as render_launch

    monkeypatch.setattr(render_launch, "BACKENDS", ("nogl-a",))  # a backend MuJoCo refuses: none can start
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    run_dir = _result(0.2).save(tmp_path / "run")
    assert main(["render", str(run_dir), "--video", str(tmp_path / "v.mp4"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavrig: error: no OpenGL backend could start") and "apt-get install libegl1" in err
    assert "Traceback" not in err and not (tmp_path / "v.mp4").exists()


def test_the_progress_bar_names_the_final_file_not_the_temporary_one(tmp_path, monkeypatch):
    from uavrig.render import video

    jobs = []

    def worker(job, tracks):
        jobs.append(job)
        import pathlib

        pathlib.Path(job["out"]).write_bytes(b"")  # what the worker writes under the temporary name
        return tmp_path / "work"

    monkeypatch.setattr(video, "run_worker", worker)
    render_tracks_video([_track(0.5)], tmp_path / "s3.mp4", fps=10, size=(64, 48), progress=True)
    (job,) = jobs
    assert job["label"] == "s3.mp4" and not job["out"].endswith("/s3.mp4")



def test_the_target_marker_leaves_the_rig_visible_once_it_is_reached(tmp_path):
    # after the move of scenario 3 the quadrotor sits on the target: the 3-D marker is drawn behind the
    # rig, so the quadrotor's blue body shows (the marker in front covered it with green)
    from PIL import Image

    from uavrig.cli import main

    assert main(["sim", "scenario3", "--ctrl", "lqr", "--out", str(tmp_path / "run"), "--quiet"]) == 0
    png = tmp_path / "f.png"
    assert main(["render", str(tmp_path / "run"), "--png", str(png), "--at", "10", "--size", "640x480"]) == 0
    a = np.asarray(Image.open(png).convert("RGB")).astype(int)
    body = (a[..., 2] > 180) & (a[..., 0] < 110) & (a[..., 1] < 160)  # the quadrotor's blue
    assert body.sum() > 200, body.sum()  # 672 px here; 0 with the marker in front


def test_read_video_names_a_file_that_is_not_a_video(tmp_path) -> None:
    bad = tmp_path / "bad.mp4"
    bad.write_text("not a video")
    with pytest.raises(OSError, match="bad.mp4: no video stream ffmpeg can read"):
        read_video(bad)
