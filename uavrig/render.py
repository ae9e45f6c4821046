"""Offscreen rendering of the rig with ``mujoco.Renderer``, without a display.

MuJoCo chooses its OpenGL backend once, when ``mujoco`` is first imported, from the ``MUJOCO_GL``
environment variable (``import mujoco`` already imports the backend's modules: PyOpenGL's EGL
bindings for ``egl``; with ``osmesa`` and no libOSMesa installed the import itself fails). The
simulation imports MuJoCo long before anyone asks for a video, and it must not load any GL for
that. So frames are rendered in a separate worker process (``python -m uavrig._render_worker``)
that is started with ``MUJOCO_GL`` set before anything imports MuJoCo:

* ``egl`` first (Mesa's software EGL on a CPU machine, the GPU elsewhere), then ``osmesa``; a
  ``MUJOCO_GL`` set by the user is tried first.
* A backend that cannot start (import or context creation fails) makes the worker exit with
  :data:`BACKEND_FAILED`; the next one is tried. When none starts, :class:`RenderBackendError`
  says what was tried and what to install.

The worker renders from a :class:`Track` (the saved run's fine state trajectory, interpolated at
the frame times), so rendering never touches the simulation. This module imports only numpy at
import time; :class:`RigRenderer` imports MuJoCo when it is built (inside the worker).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uavrig.outputs import OutputPathError as OutputPathError  # re-exported: raised for output paths

if TYPE_CHECKING:
    from uavrig.params import Params

BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Headless OpenGL backends tried in this order (after a ``MUJOCO_GL`` set by the user)."""

BACKEND_FAILED = 3
"""Exit code of the worker when its GL backend cannot start."""

INSTALL_HINT = (
    "Offscreen rendering needs EGL or OSMesa. On Debian/Ubuntu install EGL with "
    "'apt-get install libegl1 libgl1-mesa-dri' (Mesa's software renderer works without a GPU), "
    "or OSMesa with 'apt-get install libosmesa6'; then run again (or pick one with MUJOCO_GL=egl|osmesa)."
)

# The box [m] in the camera's view plane that must stay in the picture, beyond the travel range.
_RAIL_TOP = 1.35  # rail (models/rig.xml: z = 1.25, half height 0.02) plus margin
_PROP_RADIUS = 0.127
_MARGIN = 0.08
_LOAD_RADIUS = 0.05
_MAX_SWING = 0.6  # [rad] largest pendulum swing kept in the picture


class RenderError(RuntimeError):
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
        camera: Name of a camera in models/scene.xml ("front" frames the whole travel range).
        fit: Move the camera along its view axis so that the travel range fits the image's aspect.
        antialias: Multisamples of the offscreen buffer (MuJoCo's ``offsamples``; 0 = off).
        shadows: Render shadows.
        reflection: Render the floor's reflection.
        skybox: Render the skybox (else the background is black).
        overlay: Draw the text overlay (time, controller, preset, scenario).

    """

    width: int = 640
    height: int = 480
    camera: str = "front"
    fit: bool = True
    antialias: int = 0
    shadows: bool = False
    reflection: bool = False
    skybox: bool = True
    overlay: bool = True

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 8192:
                raise ValueError(f"render {name} must be an integer in 16..8192 px, got {v!r}")
        if isinstance(self.antialias, bool) or not isinstance(self.antialias, int) or self.antialias < 0:
            raise ValueError(f"render antialias must be a non-negative integer, got {self.antialias!r}")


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
        """The track of a ``uavrig.results.RunResult`` (its ``t_fine``/``x_fine``, ``t``/``reference``, ``meta``)."""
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


def run_label(meta: Mapping[str, Any]) -> str:
    """"controller / preset" from a run's meta (what the overlay and the tiles show)."""
    ctrl = str(meta.get("controller", "") or "")
    preset = meta.get("preset")
    return f"{ctrl} / {preset}" if ctrl and preset else ctrl


def view_box(p: Any) -> tuple[float, float, float, float]:
    """World box (x_min, x_max, z_min, z_max) [m] that the camera keeps in view for parameters ``p``:
    the rail, the whole travel range with the propellers, and the load swinging up to 0.6 rad.
    """
    half_w = max(1.3, p.travel + max(p.a1 + _PROP_RADIUS, p.l * math.sin(_MAX_SWING) + _LOAD_RADIUS))
    z_min = -(p.travel + max(p.a2, p.a3) + p.l + _LOAD_RADIUS)
    return (-half_w - _MARGIN, half_w + _MARGIN, z_min - _MARGIN, _RAIL_TOP + _MARGIN)


def backend_candidates(env: Mapping[str, str] | None = None) -> list[str]:
    """GL backends to try, in order: the user's ``MUJOCO_GL`` (if set), then :data:`BACKENDS`."""
    env = os.environ if env is None else env
    user = env.get("MUJOCO_GL", "").strip().lower()
    out = [user] if user else []
    return out + [b for b in BACKENDS if b not in out]


def params_from_dict(values: Mapping[str, Any] | None) -> Params:
    """``Params`` from a run's saved parameter dict: known keys applied (checked), others ignored."""
    from dataclasses import fields as dc_fields

    from uavrig.params import Params

    known = {f.name for f in dc_fields(Params)}
    return Params().with_overrides({k: v for k, v in dict(values or {}).items() if k in known},
                                   source="run meta 'params'")


class RigRenderer:
    """Renders the rig at given states with ``mujoco.Renderer`` (call inside a process whose MuJoCo
    was imported with a headless ``MUJOCO_GL``, i.e. in the render worker).

    Args:
        params: Rig parameters (a ``Params`` or its dict); the geometry follows them.
        settings: Image size, camera and quality.

    Raises:
        RenderBackendError: when the OpenGL context cannot be created.

    """

    def __init__(self, params: Any = None, settings: RenderSettings | None = None) -> None:
        import mujoco

        from uavrig.params import Params
        from uavrig.plant import build_spec

        self.settings = s = settings or RenderSettings()
        p = params if isinstance(params, Params) else params_from_dict(params)
        self.params = p
        spec = build_spec(p, scene=True)
        _style(spec)
        spec.visual.global_.offwidth = max(s.width, 16)
        spec.visual.global_.offheight = max(s.height, 16)
        spec.visual.quality.offsamples = s.antialias
        self.model = model = spec.compile()
        self.data = mujoco.MjData(model)
        self._mj = mujoco
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, s.camera)
        if cam < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"models/scene.xml has no camera '{s.camera}' (cameras: {names})")
        self.camera_id = cam
        if s.fit:
            self._fit_camera()
        body = model.body("reference")
        self._mocap = int(body.mocapid[0])
        if self._mocap < 0:
            raise ValueError("models/scene.xml: body 'reference' must be a mocap body")
        self._load_site = model.site("load").id
        try:
            self.renderer = mujoco.Renderer(model, height=s.height, width=s.width)
        except Exception as exc:  # ImportError, RuntimeError, mujoco.FatalError, ...
            raise RenderBackendError(
                f"cannot create an OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}): "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        self._option = mujoco.MjvOption()
        self._font = None

    # -- camera -----------------------------------------------------------------------------------
    def _fit_camera(self) -> None:
        mj, m = self._mj, self.model
        cam = self.camera_id
        mat = np.zeros(9)
        mj.mju_quat2Mat(mat, m.cam_quat[cam])
        rot = mat.reshape(3, 3)  # columns: camera x (right), y (up), z (backwards) in its parent frame
        if m.cam_bodyid[cam] != 0 or m.cam_mode[cam] != mj.mjtCamLight.mjCAMLIGHT_FIXED:
            return  # only fixed cameras on the world body are refitted
        x0, x1, z0, z1 = view_box(self.params)
        center = np.array([(x0 + x1) / 2, 0.0, (z0 + z1) / 2])
        tan_half = math.tan(math.radians(float(m.cam_fovy[cam])) / 2)
        aspect = self.settings.width / self.settings.height
        # Distance at which the box's half height and half width fit (plane y = 0; small tilt ignored).
        dist = max((z1 - z0) / 2 / tan_half, (x1 - x0) / 2 / (tan_half * aspect))
        m.cam_pos[cam] = center + rot[:, 2] * dist

    # -- frames -----------------------------------------------------------------------------------
    def _set(self, x: np.ndarray, reference: np.ndarray | None) -> None:
        from uavrig import coords

        qpos, qvel = coords.mujoco_from_state(np.asarray(x, dtype=float))
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        if reference is not None:
            self.data.mocap_pos[self._mocap] = [float(reference[0]), 0.0, float(reference[1])]
        self._mj.mj_kinematics(self.model, self.data)
        self._mj.mj_camlight(self.model, self.data)

    def render(
        self, x: np.ndarray, *, reference: np.ndarray | None = None, text: Sequence[str] = ()
    ) -> np.ndarray:
        """The frame (H, W, 3) uint8 at state ``x`` (8,), the ghost marker at ``reference`` (2,),
        with ``text`` lines in the top-left corner (when the overlay is on).
        """
        self._set(x, reference)
        s, mj = self.settings, self._mj
        r = self.renderer
        r.update_scene(self.data, camera=self.camera_id, scene_option=self._option)
        flags = r.scene.flags
        flags[mj.mjtRndFlag.mjRND_SHADOW] = s.shadows
        flags[mj.mjtRndFlag.mjRND_REFLECTION] = s.reflection
        flags[mj.mjtRndFlag.mjRND_SKYBOX] = s.skybox
        img = r.render()
        if s.overlay and text:
            draw_text(img, text, font=self._get_font())
        return img

    def _get_font(self) -> Any:
        if self._font is None:
            self._font = _font(overlay_font_size(self.settings.height, self.settings.width))
        return self._font

    def project(self, point: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column, row) (2,) of a world point (3,) in the last rendered camera view."""
        d, cam = self.data, self.camera_id
        pos, rot = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
        pc = rot.T @ (np.asarray(point, dtype=float) - pos)  # camera frame: looks along -z, y up
        f = (self.settings.height / 2) / math.tan(math.radians(float(self.model.cam_fovy[cam])) / 2)
        return np.array([self.settings.width / 2 + f * pc[0] / -pc[2], self.settings.height / 2 - f * pc[1] / -pc[2]])

    def load_pixel(self, x: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column, row) (2,) of the load's centre at state ``x`` (8,)."""
        self._set(x, None)
        return self.project(self.data.site_xpos[self._load_site])

    def close(self) -> None:
        """Free the GL context."""
        r = getattr(self, "renderer", None)
        if r is not None:
            r.close()
            self.renderer = None

    def __enter__(self) -> RigRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Render-only looks of rig geoms (models/rig.xml is shared with the simulation, which draws nothing):
#: a thicker, brighter rope that stands out from the vertical guide bar it hangs in front of at rest,
#: and a darker guide bar and rail so that the moving parts read first.
_GEOM_STYLE: dict[str, dict[str, Any]] = {
    "rope": {"radius": 0.008, "rgba": (1.0, 0.78, 0.2, 1.0)},
    "guide_bar": {"rgba": (0.36, 0.38, 0.42, 1.0)},
}


def _style(spec: Any) -> None:
    """Apply :data:`_GEOM_STYLE` to a scene spec (visual only: the rig's geoms carry no mass or contacts)."""
    for name, style in _GEOM_STYLE.items():
        geom = spec.geom(name)
        if geom is None:
            continue
        if "rgba" in style:
            geom.rgba = list(style["rgba"])
        if "radius" in style:
            size = list(geom.size)
            size[0] = style["radius"]
            geom.size = size


def overlay_font_size(height: int, width: int) -> int:
    """Overlay text size [px] for a frame of ``height`` x ``width``: 14 px at least (narrow tiles)."""
    return max(14, int(min(height, width * 0.75)) // 28)


def _font(size: int) -> Any:
    from PIL import ImageFont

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

    font = font or _font(overlay_font_size(img.shape[0], img.shape[1]))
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


def overlay_lines(track: Track, t: float) -> list[str]:
    """The overlay text of ``track`` at time ``t`` [s]: time, controller / preset, scenario."""
    lines = [f"t = {t:5.2f} s"]
    if track.label:
        lines.append(track.label)
    if track.title:
        lines.append(track.title)
    return lines


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame times [s] for real-time playback: k / fps for k = 0 .. floor(duration * fps), shape (n,)."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    n = int(math.floor(duration * fps + 1e-9)) + 1
    return np.arange(n) / float(fps)


# -- the worker process ----------------------------------------------------------------------------
def run_worker(job: Mapping[str, Any], tracks: Iterable[Track], *, env: Mapping[str, str] | None = None) -> Path:
    """Run a render job in a fresh process, trying each GL backend of :func:`backend_candidates`.

    Args:
        job: Job description (``kind`` "video" or "frames" and its options; see uavrig._render_worker).
        tracks: The tracks the job renders.
        env: Environment for the worker (default: this process's).

    Returns:
        The job's folder (a temporary directory that holds the job's outputs, e.g. ``frames.npz``);
        the caller removes it.

    Raises:
        RenderBackendError: when no backend could start, naming each one tried and its error.
        RenderError: when the worker failed for another reason (its error output is included).

    """
    import shutil

    base_env = dict(os.environ if env is None else env)
    workdir = Path(tempfile.mkdtemp(prefix="uavrig-render-"))
    try:
        return _run_worker(job, tracks, base_env, workdir)
    except BaseException:
        shutil.rmtree(workdir, ignore_errors=True)
        raise


def _run_worker(job: Mapping[str, Any], tracks: Iterable[Track], base_env: dict[str, str], workdir: Path) -> Path:
    paths = [str(tr.save(workdir / f"track{i}.npz")) for i, tr in enumerate(tracks)]
    status = workdir / "status.json"
    (workdir / "job.json").write_text(json.dumps({**job, "tracks": paths, "status": str(status)}))
    tried: list[str] = []
    # From a source checkout, the worker imports this very uavrig, also when it is importable only
    # through this process's sys.path (an installed uavrig is found by the same interpreter anyway).
    root = Path(__file__).resolve().parent.parent
    extra = str(root) if (root / "pyproject.toml").is_file() else ""
    pythonpath = os.pathsep.join(p for p in (extra, base_env.get("PYTHONPATH", "")) if p)
    for backend in backend_candidates(base_env):
        child_env = {**base_env, "MUJOCO_GL": backend}
        if pythonpath:
            child_env["PYTHONPATH"] = pythonpath
        if backend in ("egl", "osmesa"):
            child_env["PYOPENGL_PLATFORM"] = backend
        else:
            child_env.pop("PYOPENGL_PLATFORM", None)
        status.unlink(missing_ok=True)
        proc = _run_child(
            [sys.executable, "-m", "uavrig._render_worker", str(workdir / "job.json")],
            env=child_env, quiet=not job.get("progress"),
        )
        if proc.returncode == 0:
            return workdir
        info = json.loads(status.read_text()) if status.exists() else {}
        if proc.returncode == BACKEND_FAILED:
            tried.append(f"  MUJOCO_GL={backend}: {info.get('error', 'failed to start')}")
            continue
        detail = info.get("error") or (proc.stderr or proc.stdout or "").strip()[-3000:]
        raise RenderError(f"rendering failed (MUJOCO_GL={backend}, exit code {proc.returncode}): {detail}")
    raise RenderBackendError(
        "no OpenGL backend could start for offscreen rendering:\n" + "\n".join(tried) + "\n" + INSTALL_HINT
    )


def _run_child(argv: list[str], *, env: dict[str, str], quiet: bool) -> subprocess.CompletedProcess[str]:
    """Run the worker; when this process is interrupted (Ctrl-C, or any error), stop the worker with
    SIGTERM and wait for it, so that it closes its encoder and removes its partial output before the
    caller cleans up (the worker is killed if it has not stopped after 10 s).
    """
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE if quiet else None,
                            text=True)
    try:
        out, err = proc.communicate()
    except BaseException:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def render_states(
    states: np.ndarray,
    *,
    params: Any = None,
    references: np.ndarray | None = None,
    texts: Sequence[Sequence[str]] | None = None,
    settings: RenderSettings | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Render the rig at each state (in the render worker).

    Args:
        states: States, shape (n, 8).
        params: Rig parameters (``Params`` or dict); defaults when None.
        references: Ghost-marker positions [x_ref, y_ref], shape (n, 2); at the state's trolley when None.
        texts: Overlay lines per frame (n sequences of strings); none when None.
        settings: Image size and quality.

    Returns:
        frames (n, H, W, 3) uint8 and the load's pixel position (column, row) in each frame, (n, 2).

    """
    import shutil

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
    """Write one frame of a run (``RunResult`` or :class:`Track`) at time ``t`` [s] as a PNG (or any
    format PIL knows from the suffix), with the overlay. A single frame is cheap, so the default
    quality is higher than a video's: 4x anti-aliasing.

    Args:
        result: The run.
        path: Output image file; its folder is created.
        t: Time of the frame [s] (clipped to the run).
        size: (width, height) [px].
        settings: Quality settings (their size is replaced by ``size``).

    """
    from dataclasses import replace

    from PIL import Image

    from uavrig.outputs import check_writable

    path = check_writable(path, kinds="image")
    track = result if isinstance(result, Track) else Track.from_result(result)
    t = float(min(max(t, 0.0), track.duration))
    s = replace(settings or RenderSettings(antialias=4), width=int(size[0]), height=int(size[1]))
    frames, _ = render_states(
        track.state_at(np.array([t])), params=track.params, references=track.reference_at(np.array([t])),
        texts=[overlay_lines(track, t)], settings=s,
    )
    Image.fromarray(frames[0]).save(path, optimize=True)
    return path
