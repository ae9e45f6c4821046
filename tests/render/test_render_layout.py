"""The rendering modules split by process, the working-area framing, and what a frame shows
(reference target, the load's trail, the strip chart)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import uavrig

PKG = Path(uavrig.__file__).parent
PARENT = ("uavrig.render.frames", "uavrig.render.video", "uavrig.render.launch", "uavrig.render.base")
WORKER = ("uavrig.render.worker.main", "uavrig.render.worker.scene", "uavrig.render.worker.overlay",
          "uavrig.render.worker.writer")


def _imports(module: str) -> set[str]:
    """Every uavrig module that ``module`` imports, at the top or inside a function."""
    tree = ast.parse((PKG / f"{module.split('.', 1)[1].replace('.', '/')}.py").read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("uavrig"):
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("uavrig")}
    return out


def test_the_caller_side_never_imports_the_worker_side_and_nothing_imports_back():
    for mod in PARENT:
        assert not _imports(mod) & set(WORKER), mod
    for a in PARENT + WORKER:
        for b in _imports(a) & set(PARENT + WORKER):
            assert a not in _imports(b), f"{a} <-> {b}"
    assert not _imports("uavrig.render.base") & set(PARENT + WORKER)  # shared by both, imports neither


def _scenario3_states() -> np.ndarray:
    t = np.linspace(0.0, 6.0, 300)
    x = np.zeros((t.size, 8))
    x[:, 0] = x[:, 1] = 0.5 * (1 - np.exp(-2 * t))  # the diagonal step of scenario 3
    x[:, 3] = 0.4 * np.exp(-0.3 * t) * np.sin(3 * t)  # the load swings
    return x


def test_the_working_area_framing_shows_the_rig_large():
    from uavrig.render.base import RenderSettings
    from uavrig.render.worker.scene import RigRenderer

    states = _scenario3_states()
    refs = np.array([[0.5, 0.5]])
    settings = RenderSettings(width=1280, height=720)
    widths = {}
    for framing in ("travel", "work"):
        r = RigRenderer(None, settings, gl=False)
        if framing == "work":
            r.frame(r.work_box([states], [refs]))
        r.set_state(states[-1], None)
        tips = r.project(np.array([[-(r.params.a1 + 0.127), 0, 0.5 - 0.07], [r.params.a1 + 0.127, 0, 0.5 - 0.07]]))
        widths[framing] = float(tips[1, 0] - tips[0, 0])
        # every point of the run is in the picture
        for x in states[::10]:
            px = r.load_pixel(x)
            assert 0 < px[0] < 1280 and 0 < px[1] < 720, (framing, px)
    assert widths["travel"] < 200  # the old framing: the rig about 150 px wide
    assert widths["work"] > 1.8 * widths["travel"], widths


def test_renderer_params_are_rebuilt_the_one_way_unknown_keys_refused():
    from uavrig.params import ParamsError
    from uavrig.render.worker.scene import RigRenderer
    from uavrig.results.run import params_from_meta

    assert params_from_meta({"m1": 0.3}).m1 == 0.3
    with pytest.raises(ParamsError, match="nope"):
        RigRenderer({"nope": 1.0}, gl=False)


def test_a_still_shows_the_target_the_trail_and_the_strip_chart(tmp_path):
    from PIL import Image

    from uavrig.cli import main
    from uavrig.render.worker.overlay import CHART_BACKGROUND, TARGET_COLOUR, TRAIL_COLOUR
    from uavrig.results.run import RunResult

    t = np.linspace(0.0, 2.0, 201)
    x = np.zeros((t.size, 8))
    x[:, 0] = 0.3 * np.sin(2 * t)
    x[:, 3] = 0.3 * np.sin(4 * t)
    k = 41
    ts = np.linspace(0.0, 2.0, k)
    run = RunResult(
        t=ts, x=np.zeros((k, 8)), y=np.zeros((k, 4)), x_hat=np.full((k, 8), np.nan), x_int=np.full((k, 2), np.nan),
        reference=np.tile([0.3, -0.2], (k, 1)), u_cmd=np.zeros((k, 2)), u_applied=np.zeros((k, 2)),
        motors=np.zeros((k, 2)), compute_time=np.zeros(k), status=np.array(["ok"] * k), saturated=np.zeros(k, bool),
        t_fine=t, x_fine=x, reference_fine=np.tile([0.3, -0.2], (t.size, 1)),
        meta={"scenario": "test", "controller": "lqr", "preset": "design2", "params": {}},
    ).save(tmp_path / "run")
    png = tmp_path / "still.png"
    assert main(["render", str(run), "--png", str(png), "--at", "1.5", "--size", "320x240", "--plots"]) == 0
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)

    def near(region: np.ndarray, colour: tuple[int, int, int], tol: int = 40) -> int:
        return int((np.abs(region - np.array(colour)).max(axis=2) < tol).sum())

    chart_h = round(240 * 0.3)
    view, chart = img[: 240 - chart_h], img[240 - chart_h :]
    assert near(chart, CHART_BACKGROUND, 12) > 0.3 * chart.shape[0] * chart.shape[1]  # the chart's panel
    assert near(view, CHART_BACKGROUND, 12) < 0.05 * view.shape[0] * view.shape[1]  # not over the view
    assert near(view, TARGET_COLOUR) > 20  # the reference target's ring
    assert near(view, TRAIL_COLOUR) > 20  # the load's recent path

