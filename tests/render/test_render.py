"""Offscreen rendering: frames show the rig where the state says; GL is loaded only for rendering;
a clear message when no GL backend starts."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from uavrig.render import launch as render_launch
from uavrig.render.frames import (
    RenderBackendError,
    RenderSettings,
    Track,
    backend_candidates,
    frame_times,
    render_states,
)

SETTINGS = RenderSettings(width=320, height=240)


def _red_mask(frame: np.ndarray) -> np.ndarray:
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return (r > 120) & (r > 2 * g) & (r > 2 * b)


@pytest.fixture(scope="module")
def frames() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frames at rest, with the load swung to +0.4 rad, and with the trolley at (0.6, -0.5)."""
    states = np.zeros((3, 8))
    states[1, 3] = 0.4
    states[2, :2] = [0.6, -0.5]
    frames, load_px = render_states(states, settings=SETTINGS, texts=[["t = 0.00 s", "test"]] * 3)
    return states, frames, load_px


def test_frame_is_not_blank(frames):
    _, imgs, _ = frames
    assert imgs.shape == (3, 240, 320, 3) and imgs.dtype == np.uint8
    # A blank (single-colour) frame has no spread; the rendered scene spans far more than 20 levels.
    assert all(float(f.std()) > 20 for f in imgs)
    # The overlay box (dark, top-left) differs from the sky behind it.
    assert imgs[0, 2:12, 2:40].mean() < imgs[0, 2:12, 200:240].mean()


def test_load_is_drawn_where_the_state_says(frames):
    states, imgs, load_px = frames
    for img, (col, row) in zip(imgs, load_px, strict=True):
        # The load sphere (radius 0.05 m) covers several pixels around its projected centre: the pixel
        # there is the load's red.
        assert _red_mask(img)[int(round(row)), int(round(col))]
        # Centroid of the red pixels within 12 px of the projected centre (the red left propeller is
        # farther away) matches the projection to 2 px (disc quantization at this size is < 1 px).
        rows, cols = np.nonzero(_red_mask(img))
        near = np.hypot(rows - row, cols - col) < 12
        assert near.sum() >= 9
        assert np.hypot(rows[near].mean() - row, cols[near].mean() - col) < 2.0
    # phi > 0 swings the load towards +x: it moves right in the picture (by l sin 0.4 ~ 0.27 m,
    # more than 10 px at this scale) and up a little (l (1 - cos 0.4) ~ 0.05 m).
    assert load_px[1, 0] > load_px[0, 0] + 10
    assert load_px[1, 1] < load_px[0, 1]
    # The trolley at x = +0.6, y = -0.5 puts the load right of and below its rest position.
    assert load_px[2, 0] > load_px[0, 0] + 20 and load_px[2, 1] > load_px[0, 1] + 20


def test_track_interpolates_and_holds_the_reference():
    t = np.array([0.0, 1.0, 2.0])
    x = np.zeros((3, 8))
    x[:, 0] = [0.0, 1.0, 0.0]
    tr = Track(t=t, x=x, t_ref=np.array([0.0, 1.0]), reference=np.array([[0.0, 0.0], [0.5, 0.2]]))
    # Linear interpolation is exact for these piecewise-linear data (1e-12: rounding only).
    np.testing.assert_allclose(tr.state_at(np.array([0.5, 1.5, 3.0]))[:, 0], [0.5, 0.5, 0.0], atol=1e-12)
    held = tr.reference_at(np.array([0.0, 0.99, 1.0, 5.0]))
    np.testing.assert_array_equal(held, [[0, 0], [0, 0], [0.5, 0.2], [0.5, 0.2]])
    with pytest.raises(ValueError, match=r"\(F, 8\)"):
        Track(t=t, x=x[:, :4], t_ref=t, reference=np.zeros((3, 2)))


def test_frame_times_play_in_real_time():
    # frame k shows t = k / fps; a 10 s run at 30 fps has 301 frames (exact arithmetic, 1e-12).
    ft = frame_times(10.0, 30)
    assert ft.size == 301
    assert ft[-1] == pytest.approx(10.0, abs=1e-12)


def test_backend_order():
    assert backend_candidates({}) == ["egl", "osmesa"]
    assert backend_candidates({"MUJOCO_GL": "osmesa"}) == ["osmesa", "egl"]
    assert backend_candidates({"MUJOCO_GL": " EGL "}) == ["egl", "osmesa"]


def test_message_when_no_backend_starts(monkeypatch):
    # Two backends that cannot start (MuJoCo refuses an unknown MUJOCO_GL at import time): the
    # worker fails for each and the error names both and what to install.
    monkeypatch.setattr(render_launch, "BACKENDS", ("nogl-a", "nogl-b"))
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(RenderBackendError) as err:
        render_states(np.zeros((1, 8)), settings=SETTINGS)
    msg = str(err.value)
    assert "MUJOCO_GL=nogl-a" in msg and "MUJOCO_GL=nogl-b" in msg
    assert "libegl1" in msg and "libgl1-mesa-dri" in msg and "libosmesa6" in msg


def test_falls_back_to_the_next_backend(monkeypatch):
    # A user's MUJOCO_GL that cannot start is tried first, then egl renders the frame.
    monkeypatch.setenv("MUJOCO_GL", "nogl")
    imgs, _ = render_states(np.zeros((1, 8)), settings=RenderSettings(width=64, height=48))
    assert imgs.shape == (1, 48, 64, 3) and float(imgs.std()) > 5  # not blank (see above)


_NO_GL_SCRIPT = """
import json, sys
from uavrig.scenario.schema import Scenario
from uavrig.sim import run
from uavrig.render import frames as render
from uavrig.render import base as render_base
from uavrig.render import launch as render_launch
from uavrig.render import video  # importing these loads no GL either
sc = Scenario.from_dict({"name": "short", "duration": 0.5, "reference": {"steps": [{"t": 0.0, "x": 0.2, "y": 0.1}]}})
result = run(sc, "lqr")
assert result.complete, result.meta
gl_mods = sorted(m for m in sys.modules if m.split('.')[0] == 'OpenGL' or m in ('mujoco.egl', 'mujoco.osmesa'))
libs = sorted({l.split()[-1] for l in open('/proc/self/maps')
               if any(k in l for k in ('libEGL', 'libGL.', 'libGLX', 'libOSMesa', 'libGLESv'))})
print(json.dumps({"modules": gl_mods, "libs": libs}))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_simulation_loads_no_gl():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", _NO_GL_SCRIPT], env=env, capture_output=True, text=True, check=True)
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert found == {"modules": [], "libs": []}



@pytest.mark.parametrize("size", [(320, 180), (128, 240)])
def test_camera_frames_the_whole_travel_range(size):
    """The trolley at each corner of the travel range (|x|, |y| = 1 m) with the load swung 0.6 rad
    outwards: the load stays inside the picture, for a wide frame and for a tall tile."""
    corners = np.array([[sx, sy] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])
    states = np.zeros((4, 8))
    states[:, :2] = corners
    states[:, 3] = 0.6 * corners[:, 0]  # phi > 0 swings the load towards +x
    w, h = size
    _, load_px = render_states(states, settings=RenderSettings(width=w, height=h, overlay=False))
    # Inside by at least 1 px (the projection is exact; the margin only absorbs pixel-centre rounding).
    assert np.all((load_px[:, 0] > 1) & (load_px[:, 0] < w - 1)), load_px
    assert np.all((load_px[:, 1] > 1) & (load_px[:, 1] < h - 1)), load_px
