"""Output safety: paths checked before work, atomic files and folders, the output-folder lock."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from uavrig.files import (
    LOCK_NAME,
    OutputLockError,
    OutputPathError,
    atomic_file,
    atomic_folder,
    atomic_write_text,
    check_writable,
    folder_lock,
    is_temp_name,
)


def test_check_writable_creates_the_folder_and_leaves_no_probe(tmp_path):
    p = check_writable(tmp_path / "a" / "b" / "fig.png", kinds="figure")
    assert p.parent.is_dir()
    assert list(p.parent.iterdir()) == []


@pytest.mark.parametrize(
    ("path", "kinds", "words"),
    [
        ("/proc/x.png", "figure", "cannot write the figure /proc/x.png"),
        ("{tmp}/p.xyz", "figure", "'.xyz' is not a supported file type (use .png"),
        ("{tmp}/v.png", "video", "is not a supported file type (use .mp4"),
        ("{tmp}", "figure", "it is a folder"),
        ("{tmp}/file.txt/x.png", "figure", "is not a folder"),
        ("{tmp}/file.txt", "folder", "exists and is not a folder"),
    ],
)
def test_check_writable_refuses_with_one_line(tmp_path, path, kinds, words):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(OutputPathError) as err:
        check_writable(path.format(tmp=tmp_path), kinds=kinds)
    msg = str(err.value)
    assert words in msg and "\n" not in msg


def test_atomic_file_renames_only_on_success(tmp_path):
    final = tmp_path / "out.json"
    final.write_text("old")
    with pytest.raises(RuntimeError), atomic_file(final) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".json" and is_temp_name(tmp)
        tmp.write_text("half")
        raise RuntimeError("writer failed")
    assert final.read_text() == "old"  # untouched
    with pytest.raises(KeyboardInterrupt), atomic_file(tmp_path / "new.txt") as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no temp, no new.txt
    atomic_write_text(final, "new")
    assert final.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_atomic_folder_new_and_merged(tmp_path):
    run = tmp_path / "run"
    with atomic_folder(run, last="meta.json") as tmp:
        (tmp / "series.npz").write_text("s1")
        (tmp / "meta.json").write_text("m1")
    assert {p.name: p.read_text() for p in run.iterdir()} == {"series.npz": "s1", "meta.json": "m1"}
    (run / "states.png").write_text("figure")  # a file of the user's beside the run is kept
    with pytest.raises(KeyboardInterrupt), atomic_folder(run, last="meta.json") as tmp:
        (tmp / "series.npz").write_text("half")
        raise KeyboardInterrupt
    assert (run / "series.npz").read_text() == "s1"
    with atomic_folder(run, last="meta.json") as tmp:
        (tmp / "series.npz").write_text("s2")
        (tmp / "meta.json").write_text("m2")
    assert {p.name: p.read_text() for p in run.iterdir()} == {"series.npz": "s2", "meta.json": "m2",
                                                             "states.png": "figure"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary folder left


_HOLD = textwrap.dedent("""
    import sys, time
    from uavrig.files import folder_lock
    with folder_lock(sys.argv[1]):
        print("locked", flush=True)
        time.sleep(float(sys.argv[2]))
        open(sys.argv[1] + "/holder-done", "w").close()
""")


def _holder(folder, seconds):
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(folder), str(seconds)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_folder_lock_refuses_a_second_process_naming_its_pid(tmp_path):
    proc = _holder(tmp_path, 30)
    try:
        with pytest.raises(OutputLockError) as err, folder_lock(tmp_path):
            pass
        assert f"pid {proc.pid}" in str(err.value)
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    # the holder died without releasing: its lock file remains, and is taken over at once
    assert (tmp_path / LOCK_NAME).exists()
    with folder_lock(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().split()[0] == str(os.getpid())
    assert not (tmp_path / LOCK_NAME).exists()


def test_folder_lock_waits_for_the_holder(tmp_path):
    proc = _holder(tmp_path, 0.5)
    try:
        with folder_lock(tmp_path, wait=20):
            assert (tmp_path / "holder-done").exists()  # we got the lock only after the holder had finished
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


def test_folder_lock_is_reentrant_in_one_process(tmp_path):
    with folder_lock(tmp_path), folder_lock(tmp_path / "."):
        pass
    assert not (tmp_path / LOCK_NAME).exists()


def _sigint_during_video(tmp_path):
    """Start `uavrig sim --video` in its own process group, press Ctrl-C (SIGINT to the group) once the
    video is being encoded, and return (process, final video path)."""
    import signal
    import time

    import yaml

    scenario = tmp_path / "two.yaml"
    scenario.write_text(yaml.safe_dump({"name": "two", "duration": 2.0, "reference": {"steps": [
        {"t": 0.0, "x": 0.4, "y": 0.2}]}}))
    video = tmp_path / "v" / "run.mp4"
    argv = [sys.executable, "-m", "uavrig.cli", "sim", str(scenario), "--ctrl", "lqr", "--out", str(tmp_path / "run"),
            "--video", str(video), "--fps", "240", "--size", "320x240"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if any(is_temp_name(p) and p.stat().st_size > 0 for p in video.parent.glob(".*")):
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the video was finished before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C on a terminal does: the whole foreground group
    out, err = proc.communicate(timeout=120)
    return proc, video, out, err


@pytest.mark.slow
def test_ctrl_c_during_sim_video_leaves_no_file_under_the_final_name(tmp_path):
    proc, video, out, err = _sigint_during_video(tmp_path)
    assert proc.returncode == 130, err
    assert "uavrig: interrupted" in err
    assert "final error" in out  # the metrics were printed before rendering started
    assert not video.exists()
    assert [p.name for p in video.parent.iterdir()] == []  # no temporary file either
    assert (tmp_path / "run" / "meta.json").is_file()  # the run itself was saved before rendering


def test_a_second_sim_into_a_locked_folder_is_refused_naming_the_holder(tmp_path, capsys):
    from uavrig.cli import main

    out = tmp_path / "run"
    proc = _holder(out, 30)
    try:
        assert main(["sim", "scenario1", "--ctrl", "lqr", "--out", str(out)]) == 2
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    err = capsys.readouterr().err
    assert f"pid {proc.pid}" in err and err.count("\n") == 1
    assert not (out / "meta.json").exists()  # refused before running


def test_a_second_hil_server_into_a_locked_folder_is_refused_before_it_listens(tmp_path, capsys):
    from uavrig.cli import main

    out = tmp_path / "hil"
    proc = _holder(out, 30)
    try:
        assert main(["hil", "serve", "scenario3", "--port", "0", "--wait", "0.2", "--out", str(out)]) == 2
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    err = capsys.readouterr().err
    assert f"pid {proc.pid}" in err and err.count("\n") == 1, err  # one line, and no "serving ..." line before it
    assert not (out / "meta.json").exists()
