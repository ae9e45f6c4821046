"""Compare controllers on one scenario: run each (or reuse its saved run), overlay the states and the
inputs in two figures, tabulate the metrics (markdown and JSON), and optionally render a tiled video.

Saved runs live in ``<out>/runs/<scenario>_<controller>/`` (see :mod:`uavrig.results`). A saved run
is reused when its meta matches what a new run would be: the same scenario data, controller, preset,
settings and uavrig version; otherwise the controller runs again and the folder is overwritten.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig import __version__


@dataclass(frozen=True)
class CompareOutputs:
    """What :func:`compare` wrote.

    Attributes:
        runs: Saved run folder per controller.
        reused: Controllers whose saved run was reused (not run again).
        states_figure: Figure of the states, all controllers overlaid.
        inputs_figure: Figure of the inputs, all controllers overlaid.
        table_md: Metrics table (markdown).
        table_json: Metrics per controller (JSON).
        video: Side-by-side video, or None.

    """

    runs: dict[str, Path]
    reused: tuple[str, ...]
    states_figure: Path
    inputs_figure: Path
    table_md: Path
    table_json: Path
    video: Path | None = None
    results: list[Any] = field(default_factory=list, repr=False, compare=False)

    def files(self) -> list[Path]:
        """Every file written (figures, tables, video)."""
        out = [self.states_figure, self.inputs_figure, self.table_md, self.table_json]
        return out + ([self.video] if self.video else [])


def slug(text: str) -> str:
    """A file-name-safe form of a scenario or controller name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", str(text)).strip("-") or "run"


def expected_meta(scenario: Any, controller: str, preset: str | None = None) -> dict[str, Any]:
    """The meta keys a new run of ``controller`` on ``scenario`` would have that decide reuse.

    Scenario, controller name, preset and settings come from :func:`uavrig.sim.resolve`, the same
    resolution :func:`uavrig.sim.run` applies (a ``file.py:Class`` controller is named by its class).
    """
    from uavrig.results import to_jsonable
    from uavrig.sim import resolve

    sc, _cls, name, preset_name, settings = resolve(scenario, controller, preset=preset)
    return {
        "scenario": sc.name,
        "scenario_data": to_jsonable(sc.raw),
        "controller": name,
        "preset": preset_name,
        "settings": to_jsonable(settings),
        "uavrig_version": __version__,
    }


def saved_run_matches(folder: Path, expected: dict[str, Any]) -> bool:
    """True when ``folder`` holds a saved run whose meta has every key of ``expected`` equal."""
    meta_file = folder / "meta.json"
    if not (meta_file.is_file() and (folder / "series.npz").is_file() and (folder / "metrics.json").is_file()):
        return False
    try:
        meta = json.loads(meta_file.read_text())
    except (OSError, ValueError):
        return False
    return all(meta.get(k) == v for k, v in expected.items())


def run_or_reuse(
    scenario: Any, controller: str, folder: Path, *, preset: str | None = None, rerun: bool = False,
    progress: bool = False,
) -> tuple[Any, bool]:
    """The run of ``controller`` on ``scenario``: loaded from ``folder`` when its meta matches (and
    ``rerun`` is False), else simulated and saved there. Returns (RunResult, reused).
    """
    from uavrig.results import RunResult
    from uavrig.sim import run

    if not rerun and saved_run_matches(folder, expected_meta(scenario, controller, preset)):
        return RunResult.load(folder), True
    result = run(scenario, controller, preset=preset, progress=progress)
    result.save(folder)
    return result, False


# -- metrics table ---------------------------------------------------------------------------------
def _fmt(v: Any, scale: float = 1.0, digits: int = 2) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v * scale:.{digits}f}"
    return str(v)


def _get(m: dict[str, Any], path: str) -> Any:
    cur: Any = m
    for key in path.split("."):
        if not isinstance(cur, dict):
            return None
        cur = cur.get(key)
    return cur


#: (column title, metrics key path, scale, digits) of the markdown table.
TABLE_COLUMNS: tuple[tuple[str, str, float, int], ...] = (
    ("rise x [s]", "rise_time.x", 1.0, 2),
    ("rise y [s]", "rise_time.y", 1.0, 2),
    ("settle x [s]", "settling_time.x", 1.0, 2),
    ("settle y [s]", "settling_time.y", 1.0, 2),
    ("overshoot x [%]", "overshoot_pct.x", 1.0, 1),
    ("overshoot y [%]", "overshoot_pct.y", 1.0, 1),
    ("final err x [mm]", "final_error.x", 1e3, 1),
    ("final err y [mm]", "final_error.y", 1e3, 1),
    ("max abs phi [rad]", "max_abs_phi", 1.0, 3),
    ("residual swing [rad]", "residual_swing", 1.0, 4),
    ("peak T [N]", "peak_T", 1.0, 1),
    ("peak abs M [N m]", "peak_abs_M", 1.0, 2),
    ("saturated [%]", "saturated_fraction", 100.0, 1),
    ("step median [ms]", "compute_time_ms.median", 1.0, 2),
    ("step p95 [ms]", "compute_time_ms.p95", 1.0, 2),
)


def _label(result: Any) -> str:
    """"controller / preset" of a run, as its video tile shows it."""
    from uavrig.render import run_label

    return run_label(result.meta) or "?"


def metrics_markdown(results: Sequence[Any], *, title: str = "") -> str:
    """Metrics of several runs as a markdown table (one row per run; "-" where undefined)."""
    head = ["controller / preset", "status"] + [c[0] for c in TABLE_COLUMNS]
    lines = ([f"## {title}", ""] if title else []) + [
        "| " + " | ".join(head) + " |",
        "|" + "|".join(["---"] * len(head)) + "|",
    ]
    for r in results:
        m = r.metrics
        status = "diverged" if m.get("diverged") else ("complete" if m.get("complete", True) else "incomplete")
        cells = [_label(r), status] + [_fmt(_get(m, key), scale, d) for _, key, scale, d in TABLE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Rise time 10-90 %, settling time 2 % band; metrics of the true state (see uavrig/metrics.py).")
    return "\n".join(lines) + "\n"


def metrics_json(results: Sequence[Any]) -> dict[str, Any]:
    """Metrics of several runs keyed by "controller / preset" (JSON-compatible)."""
    from uavrig.results import to_jsonable

    return {_label(r): to_jsonable(r.metrics) for r in results}


# -- the comparison --------------------------------------------------------------------------------
def compare(
    scenario: Any,
    controllers: Sequence[str],
    out: str | Path,
    *,
    runs_dir: str | Path | None = None,
    video: bool = False,
    fps: float = 30,
    size: tuple[int, int] = (1280, 720),
    rerun: bool = False,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    render_settings: Any = None,
) -> CompareOutputs:
    """Run (or reuse) each controller on ``scenario`` and write the comparison into ``out``.

    Files (``<s>`` the scenario's name): ``compare_<s>_states.png``, ``compare_<s>_inputs.png``,
    ``compare_<s>_metrics.md``, ``compare_<s>_metrics.json`` and, with ``video``, ``compare_<s>.mp4``;
    runs are saved in ``runs_dir`` (default ``<out>/runs``).

    Args:
        scenario: A Scenario, a built-in scenario name or a YAML path.
        controllers: Controller names (or ``file.py:Class``), at least one.
        out: Output folder (created).
        runs_dir: Where runs are saved and looked for.
        video: Also render the side-by-side video.
        fps: Video frame rate.
        size: Video (width, height) [px].
        rerun: Run every controller again even if a matching saved run exists.
        progress: Progress output of the simulations and the video on the terminal.
        log: Called with a line of text per step (e.g. ``print``).
        render_settings: Video quality (``uavrig.render.RenderSettings``); the fast defaults when None.

    """
    from uavrig import plots
    from uavrig.registry import load_controller_class
    from uavrig.scenario import load_scenario

    if not controllers:
        raise ValueError("no controllers to compare")
    sc = load_scenario(scenario)
    for ctrl in controllers:  # an unknown name fails before anything runs
        load_controller_class(ctrl)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs_root = Path(runs_dir) if runs_dir is not None else out / "runs"
    say = log or (lambda _s: None)
    results, runs, reused = [], {}, []
    for ctrl in controllers:
        folder = runs_root / f"{slug(sc.name)}_{slug(ctrl)}"
        result, was_reused = run_or_reuse(sc, ctrl, folder, rerun=rerun, progress=progress)
        say(f"{ctrl}: {'reused saved run' if was_reused else 'ran'} {folder}")
        results.append(result)
        runs[ctrl] = folder
        if was_reused:
            reused.append(ctrl)
    stem = f"compare_{slug(sc.name)}"
    title = f"{sc.name}: " + ", ".join(_label(r) for r in results)
    states = plots.plot_states(results, out / f"{stem}_states.png", title=title)
    inputs = plots.plot_inputs(results, out / f"{stem}_inputs.png", title=title)
    md = out / f"{stem}_metrics.md"
    md.write_text(metrics_markdown(results, title=f"Metrics, {sc.name}"))
    js = out / f"{stem}_metrics.json"
    js.write_text(json.dumps(metrics_json(results), indent=2, allow_nan=False) + "\n")
    vid = None
    if video:
        from uavrig.video import render_compare_video

        vid = render_compare_video(results, out / f"{stem}.mp4", fps=fps, size=size, progress=progress,
                                   settings=render_settings)
    return CompareOutputs(runs=runs, reused=tuple(reused), states_figure=Path(states), inputs_figure=Path(inputs),
                          table_md=md, table_json=js, video=vid, results=results)
