"""The rig's 3-D view in the render worker: :class:`RigRenderer` (``mujoco.Renderer`` offscreen), its
camera framing and the render-only looks of the rig.

Call it only inside a process whose MuJoCo was imported with a headless ``MUJOCO_GL`` (the render
worker, see :mod:`uavrig.render.launch`); MuJoCo is imported when a renderer is built.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from uavrig.render.base import LOAD_RADIUS, PROP_RADIUS, RenderBackendError, RenderSettings, view_box

#: Margin [m] around the working area, and its smallest size [m] (a tiny motion is not blown up).
WORK_MARGIN = 0.12
WORK_MIN_SIZE = (1.0, 0.8)
_WORK_SAMPLES = 400  # states sampled along each run to find its working area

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



#: How far behind the rig's plane (along +y, away from the cameras) the 3-D target marker is drawn [m]:
#: the trolley and the quadrotor, which sit on the target once it is reached, stay in front of it.
MARKER_DEPTH = 0.12

class RigRenderer:
    """Renders the rig at given states with ``mujoco.Renderer``.

    Args:
        params: Rig parameters (a ``Params`` or its dict, as saved in a run's meta); the geometry follows them.
        settings: Image size, camera, framing and quality.
        box: World box (x_min, x_max, z_min, z_max) [m] that a fitted fixed camera frames; when None,
            the whole travel range (see :meth:`work_box` for a run's working area).
        gl: Create the OpenGL context (False: kinematics, framing and projection only).

    Raises:
        RenderBackendError: when the OpenGL context cannot be created.

    """

    def __init__(self, params: Any = None, settings: RenderSettings | None = None,
                 box: Sequence[float] | None = None, *, gl: bool = True) -> None:
        import mujoco

        from uavrig.model.plant import build_spec
        from uavrig.params import Params
        from uavrig.results.run import params_from_meta

        self.settings = s = settings or RenderSettings()
        p = params if isinstance(params, Params) else params_from_meta(params)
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
        self._cam_pos0 = model.cam_pos[cam].copy()
        if s.fit:
            self.frame(box if box is not None else view_box(p))
        body = model.body("reference")
        self._mocap = int(body.mocapid[0])
        if self._mocap < 0:
            raise ValueError("models/scene.xml: body 'reference' must be a mocap body")
        self._load_site = model.site("load").id
        self._props = [model.geom(n).id for n in ("prop_left", "prop_right")]
        self._trolley = model.body("trolley").id
        self.renderer = None
        try:
            if gl:
                self.renderer = mujoco.Renderer(model, height=s.height, width=s.width)
        except Exception as exc:  # ImportError, RuntimeError, mujoco.FatalError, ...
            raise RenderBackendError(
                f"cannot create an OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}): "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        self._option = mujoco.MjvOption()
        self._font = None

    # -- camera -----------------------------------------------------------------------------------
    @property
    def fixed_camera(self) -> bool:
        """True when the camera is fixed on the world body (it is framed by a box; others move)."""
        m, mj = self.model, self._mj
        return bool(m.cam_bodyid[self.camera_id] == 0 and m.cam_mode[self.camera_id] == mj.mjtCamLight.mjCAMLIGHT_FIXED)

    def frame(self, box: Sequence[float], *, fill: float = 0.94) -> None:
        """Place a fixed camera (orientation kept) so that the world box (x_min, x_max, z_min, z_max)
        [m] in the plane y = 0 fills ``fill`` of the image in its tighter direction, centred: the
        box's corners are projected exactly (the camera's tilt included), a few fixed-point steps.
        """
        mj, m = self._mj, self.model
        cam = self.camera_id
        if not self.fixed_camera:
            return  # only fixed cameras on the world body are refitted
        mat = np.zeros(9)
        mj.mju_quat2Mat(mat, m.cam_quat[cam])
        rot = mat.reshape(3, 3)  # columns: camera x (right), y (up), z (backwards) in its parent frame
        x0, x1, z0, z1 = (float(v) for v in box)
        corners = np.array([[x, 0.0, z] for x in (x0, x1) for z in (z0, z1)])
        tan_half = math.tan(math.radians(float(m.cam_fovy[cam])) / 2)
        aspect = self.settings.width / self.settings.height
        center = corners.mean(axis=0)
        dist = max((z1 - z0) / 2 / tan_half, (x1 - x0) / 2 / (tan_half * aspect))
        pos = center + rot[:, 2] * dist
        for _ in range(12):
            pc = (corners - pos) @ rot  # camera frame; the view is along -z
            depth = -pc[:, 2]
            u, v = pc[:, 0] / depth / (tan_half * aspect), pc[:, 1] / depth / tan_half  # in -1..1 when inside
            du, dv = (u.max() + u.min()) / 2, (v.max() + v.min()) / 2
            scale = max(u.max() - u.min(), v.max() - v.min()) / (2 * fill)
            mean_depth = float(depth.mean())
            pos = pos + rot[:, 0] * du * mean_depth * tan_half * aspect + rot[:, 1] * dv * mean_depth * tan_half
            pos = pos + rot[:, 2] * (scale - 1.0) * mean_depth
            if abs(scale - 1.0) < 1e-4 and abs(du) < 1e-4 and abs(dv) < 1e-4:
                break
        m.cam_pos[cam] = pos

    def work_box(self, states: Sequence[np.ndarray], references: Sequence[np.ndarray] = ()) -> tuple[float, ...]:
        """The world box (x_min, x_max, z_min, z_max) [m] of a run's working area: every position of
        the propellers, the trolley and the load over the given states (each (n, 8), sampled), and
        the reference targets (each (m, 2)), plus :data:`WORK_MARGIN`, at least :data:`WORK_MIN_SIZE`.
        """
        pts: list[np.ndarray] = []
        for xs in states:
            xs = np.asarray(xs, dtype=float).reshape(-1, 8)
            idx = np.unique(np.linspace(0, len(xs) - 1, min(len(xs), _WORK_SAMPLES)).astype(int))
            for x in xs[idx]:
                self.set_state(x, None)
                d = self.data
                load = d.site_xpos[self._load_site]
                pts += [load[[0, 2]] + [LOAD_RADIUS, LOAD_RADIUS], load[[0, 2]] - [LOAD_RADIUS, LOAD_RADIUS]]
                for g in self._props:
                    c = d.geom_xpos[g][[0, 2]]
                    pts += [c + [PROP_RADIUS, 0.02], c - [PROP_RADIUS, 0.02]]
                pts.append(d.xpos[self._trolley][[0, 2]] + [0.0, 0.06])
        for r in references:
            r = np.asarray(r, dtype=float).reshape(-1, 2)
            pts += [r.min(axis=0) - 0.1, r.max(axis=0) + 0.1]
        if not pts:
            return view_box(self.params)
        a = np.array(pts)
        lo, hi = a.min(axis=0) - WORK_MARGIN, a.max(axis=0) + WORK_MARGIN
        for i, least in enumerate(WORK_MIN_SIZE):
            grow = max(0.0, least - (hi[i] - lo[i])) / 2
            lo[i] -= grow
            hi[i] += grow
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    # -- frames -----------------------------------------------------------------------------------
    def set_state(self, x: np.ndarray, reference: np.ndarray | None) -> None:
        """Pose the rig at state ``x`` (8,) and, when given, the target disc at ``reference`` (2,)."""
        from uavrig import coords

        qpos, qvel = coords.mujoco_from_state(np.asarray(x, dtype=float))
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        if reference is not None:
            self.data.mocap_pos[self._mocap] = [float(reference[0]), MARKER_DEPTH, float(reference[1])]
        self._mj.mj_kinematics(self.model, self.data)
        self._mj.mj_camlight(self.model, self.data)

    def render(
        self, x: np.ndarray, *, reference: np.ndarray | None = None, text: Sequence[str] = ()
    ) -> np.ndarray:
        """The frame (H, W, 3) uint8 at state ``x`` (8,), the ghost marker at ``reference`` (2,),
        with ``text`` lines in the top-left corner (when the overlay is on).
        """
        from uavrig.render.worker.overlay import draw_text

        self.set_state(x, reference)
        s, mj = self.settings, self._mj
        r = self.renderer
        r.update_scene(self.data, camera=self.camera_id, scene_option=self._option)
        flags = r.scene.flags
        flags[mj.mjtRndFlag.mjRND_SHADOW] = s.shadows
        flags[mj.mjtRndFlag.mjRND_REFLECTION] = s.reflection
        flags[mj.mjtRndFlag.mjRND_SKYBOX] = s.skybox
        img = r.render()
        if s.overlay and text:
            draw_text(img, text, font=self.text_font())
        return img

    def text_font(self) -> Any:
        """The overlay's font for this image size (made once)."""
        from uavrig.render.worker.overlay import font_for

        if self._font is None:
            self._font = font_for(self.settings.height, self.settings.width)
        return self._font

    def load_position(self) -> np.ndarray:
        """World position (3,) of the load's centre at the state last set."""
        return self.data.site_xpos[self._load_site].copy()

    def project(self, point: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column, row) of world points (3,) or (n, 3) in the last set camera view."""
        d, cam = self.data, self.camera_id
        pos, rot = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
        pts = np.atleast_2d(np.asarray(point, dtype=float))
        pc = (pts - pos) @ rot  # camera frame: looks along -z, y up
        f = (self.settings.height / 2) / math.tan(math.radians(float(self.model.cam_fovy[cam])) / 2)
        depth = np.maximum(-pc[:, 2], 1e-9)
        px = np.stack([self.settings.width / 2 + f * pc[:, 0] / depth, self.settings.height / 2 - f * pc[:, 1] / depth],
                      axis=1)
        return px[0] if np.ndim(point) == 1 else px

    def load_pixel(self, x: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column, row) (2,) of the load's centre at state ``x`` (8,)."""
        self.set_state(x, None)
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
