"""Compare controllers on one scenario: run each (or reuse its saved run), overlay the states and the
inputs in two figures, tabulate the metrics (markdown and JSON), and optionally render a tiled video.

Saved runs live in ``<out>/runs/<scenario>_<controller>/`` (see :mod:`uavrig.results.run`). A saved run
is reused only when its fingerprint (:mod:`uavrig.results.provenance`) matches what a new run would have: the
same resolved scenario (every field, the seed included), controller, preset, settings, parameters,
uavrig's code and a plugin's file; otherwise the controller runs again and the folder is rewritten.
The output prints which runs were reused. ``fresh=True`` (``--fresh``) runs everything again.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig.files import slug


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


def expected_meta(scenario: Any, controller: str, preset: str | None = None,
                  overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The meta keys that a saved run must have equal to be reused for ``controller`` on ``scenario``:
    its fingerprint (:mod:`uavrig.results.provenance`: the resolved scenario, controller, preset, settings,
    parameters and code) and, for readers, the scenario and controller names.

    The resolution is :func:`uavrig.sim.resolve`, the one :func:`uavrig.sim.run` applies (a
    ``file.py:Class`` controller is named by its class).
    """
    from uavrig.sim import provenance_stamp, resolve

    sc, cls, name, preset_name, settings = resolve(scenario, controller, preset=preset, overrides=overrides)
    stamp = provenance_stamp(sc, cls, name=name, spec=controller, preset=preset_name, settings=settings)
    return {"scenario": sc.name, "controller": name, **stamp}


def _saved_meta(folder: Path) -> dict[str, Any] | None:
    meta_file = folder / "meta.json"
    if not (meta_file.is_file() and (folder / "series.npz").is_file() and (folder / "metrics.json").is_file()):
        return None
    try:
        meta = json.loads(meta_file.read_text())
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) else None


def saved_run_matches(folder: Path, expected: dict[str, Any]) -> bool:
    """True when ``folder`` holds a complete saved run whose meta has every key of ``expected`` equal
    (a run saved without a fingerprint never matches one that has it).
    """
    meta = _saved_meta(Path(folder))
    return meta is not None and all(meta.get(k) == v for k, v in expected.items())


REUSED_NOTE = "same scenario, settings, parameters and code"


def run_or_reuse(
    scenario: Any, controller: str, folder: Path, *, preset: str | None = None, fresh: bool = False,
    progress: bool = False, rerun: bool = False, log: Callable[[str], None] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> tuple[Any, bool]:
    """The run of ``controller`` on ``scenario``: loaded from ``folder`` when its fingerprint matches
    (and ``fresh`` is False), else simulated and saved there. Returns (RunResult, reused).

    ``overrides``: settings over the preset's (as :func:`uavrig.sim.run`'s; part of the fingerprint).

    ``rerun`` is the older name of ``fresh``. ``log`` (e.g. ``print``) gets one line saying whether
    the run was reused or run, and why a saved run there was not used.
    """
    from uavrig.results.provenance import changed_parts
    from uavrig.results.run import RunResult
    from uavrig.sim import run

    folder = Path(folder)
    say = log or (lambda _s: None)
    label = str(controller)
    expected = expected_meta(scenario, controller, preset, overrides)
    saved = _saved_meta(folder)
    damaged = ""
    if not (fresh or rerun) and saved is not None and all(saved.get(k) == v for k, v in expected.items()):
        try:
            loaded = RunResult.load(folder)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:  # a truncated or edited file
            damaged = f"the saved run there is damaged ({type(exc).__name__}: {exc})"
        else:
            say(f"{label}: reused saved run {folder} ({REUSED_NOTE})")
            return loaded, True
    if fresh or rerun:
        why = "--fresh"
    elif damaged:
        why = damaged
    elif saved is None:
        why = "no saved run"
    else:
        why = "saved run there differs in: " + ", ".join(
            changed_parts(saved.get("fingerprint_parts"), expected["fingerprint_parts"],
                          old_files=saved.get("fingerprint_files"), new_files=expected.get("fingerprint_files"))
            or ["scenario name"])
    say(f"{label}: running ({why})")
    result = run(scenario, controller, preset=preset, overrides=overrides, progress=progress)
    result.save(folder)
    say(f"{label}: ran, saved in {folder}")
    return result, False


def check_settings(scenario: Any, controller: str, overrides: Mapping[str, Any] | None,
                   preset: str | None = None) -> None:
    """Refuse settings ``controller`` would refuse on ``scenario`` (with ``preset``, else the scenario's choice
    or the default), before any plant or design is built.

    Raises:
        uavrig.sim.ControllerSetupError: naming the controller and the setting.

    """
    from uavrig.sim import ControllerSetupError, resolve

    sc, cls, name, preset_name, merged = resolve(scenario, controller, preset=preset, overrides=overrides)
    try:
        cls.check_settings(merged, Ts=sc.Ts)
    except (ValueError, TypeError, KeyError) as exc:
        sources = ([f"preset '{preset_name}'"] if preset_name else []) + (["--set"] if overrides else [])
        label = f"controller '{name}'" + (f" ({', '.join(sources)})" if sources else "")
        raise ControllerSetupError(f"{label}: {exc}") from exc


# -- metrics table ---------------------------------------------------------------------------------
def _label(result: Any) -> str:
    """"controller / preset" of a run, as its video tile shows it."""
    from uavrig.render.frames import run_label

    return run_label(result.meta) or "?"


def metrics_markdown(results: Sequence[Any], *, title: str = "",
                     settings: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """Metrics of several runs as a markdown table (one row per run; "-" where undefined), columns
    from :data:`uavrig.results.tables.COLUMNS`; ``settings`` (by controller, as given to :func:`compare`) are
    named under the table when any were given.
    """
    from uavrig.results import tables

    rows = [([_label(r), tables.status(r.metrics)], r.metrics) for r in results]
    lines = [f"## {title}", ""] if title else []
    lines.append(tables.markdown_table(rows, ["controller / preset", "status"]))
    lines.append("Rise time 10-90 %, settling time 2 % band; metrics of the true state (uavrig/results/metrics.py).")
    given = {c: s for c, s in (settings or {}).items() if s}
    if given:
        lines.append("Settings given (--set): " + "; ".join(
            f"{c}: " + ", ".join(f"{k}={json.dumps(v, default=str)}" for k, v in s.items()) for c, s in given.items()))
    return "\n".join(lines) + "\n"


def metrics_json(results: Sequence[Any]) -> dict[str, Any]:
    """Metrics of several runs keyed by "controller / preset" (JSON-compatible)."""
    from uavrig.results.run import to_jsonable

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
    fresh: bool = False,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    render_settings: Any = None,
    rerun: bool = False,
    settings: Mapping[str, Mapping[str, Any]] | None = None,
    presets: Mapping[str, str | None] | None = None,
) -> CompareOutputs:
    """Run (or reuse) each controller on ``scenario`` and write the comparison into ``out``.

    Files (``<s>`` the scenario's name): ``compare_<s>_states.png``, ``compare_<s>_inputs.png``,
    ``compare_<s>_metrics.md``, ``compare_<s>_metrics.json`` and, with ``video``, ``compare_<s>.mp4``;
    runs are saved in ``runs_dir`` (default ``<out>/runs``). Every file is written atomically, and
    ``out`` is locked for the duration (:func:`uavrig.files.folder_lock`): a second comparison into
    the same folder is refused while this one runs.

    Args:
        scenario: A Scenario, a built-in scenario name or a YAML path.
        controllers: Controller names (or ``file.py:Class``), at least one.
        out: Output folder (created).
        runs_dir: Where runs are saved and looked for.
        video: Also render the side-by-side video (reused when its runs and settings are unchanged).
        fps: Video frame rate.
        size: Video (width, height) [px].
        fresh: Run every controller again (and render the video again) even if saved ones match.
        progress: Progress output of the simulations and the video on the terminal.
        log: Called with a line of text per step (e.g. ``print``).
        render_settings: Video quality (``uavrig.render.frames.RenderSettings``); the fast defaults when None.
        rerun: Older name of ``fresh``.
        settings: Settings over the preset's, by controller (as given in ``controllers``); every
            controller's are checked before any runs (:class:`uavrig.sim.ControllerSetupError`).
        presets: The preset of a controller (by name), instead of the scenario's choice or its default
            (``compare --settings FILE``).

    """
    from uavrig.files import atomic_write_text, check_writable, folder_lock
    from uavrig.registry import load_controller_class
    from uavrig.results import plots
    from uavrig.scenario.schema import load_scenario

    if not controllers:
        raise ValueError("no controllers to compare")
    fresh = fresh or rerun
    sc = load_scenario(scenario)
    for ctrl in controllers:  # an unknown name fails before anything runs
        load_controller_class(ctrl)
    settings = {ctrl: dict((settings or {}).get(ctrl) or {}) for ctrl in controllers}
    unknown = sorted(set(settings) - set(controllers))
    if unknown:
        raise ValueError(f"settings for controllers not compared: {unknown}")
    presets = dict(presets or {})
    for ctrl in controllers:  # ... and so do bad settings (the last controller's before the first runs)
        check_settings(sc, ctrl, settings[ctrl], presets.get(ctrl))
    out = check_writable(out, kinds="folder")
    runs_root = Path(runs_dir) if runs_dir is not None else out / "runs"
    say = log or (lambda _s: None)
    stem = f"compare_{slug(sc.name)}"
    with folder_lock(out), folder_lock(runs_root):
        results, runs, reused = [], {}, []
        for ctrl in controllers:
            folder = runs_root / f"{slug(sc.name)}_{slug(ctrl)}"
            result, was_reused = run_or_reuse(sc, ctrl, folder, preset=presets.get(ctrl), fresh=fresh,
                                              progress=progress, log=say, overrides=settings[ctrl] or None)
            results.append(result)
            runs[ctrl] = folder
            if was_reused:
                reused.append(ctrl)
        title = f"{sc.name}: " + ", ".join(_label(r) for r in results)
        states, inputs = out / f"{stem}_states.png", out / f"{stem}_inputs.png"
        plots.plot_states(results, states, title=title)
        plots.plot_inputs(results, inputs, title=title)
        md = atomic_write_text(out / f"{stem}_metrics.md", metrics_markdown(results, title=f"Metrics, {sc.name}",
                                                                                  settings=settings))
        js = atomic_write_text(out / f"{stem}_metrics.json",
                               json.dumps(metrics_json(results), indent=2, allow_nan=False) + "\n")
        vid = None
        if video:
            from uavrig.render import video as videos

            vid = out / f"{stem}.mp4"
            stamp = videos.video_fingerprint(results, fps=fps, size=size, settings=render_settings)
            if not fresh and videos.video_is_current(vid, stamp):
                say(f"video: reused {vid} (same runs and render settings)")
            else:
                videos.render_compare_video(results, vid, fps=fps, size=size, progress=progress,
                                            settings=render_settings)
    return CompareOutputs(runs=runs, reused=tuple(reused), states_figure=states, inputs_figure=inputs,
                          table_md=md, table_json=js, video=vid, results=results)
