"""``uavrig sim`` (one closed-loop run: metrics, saved run, figures, video) and ``uavrig list``.

Exit codes of ``sim``: 0 when the run completed, 1 when it diverged (the partial run is still saved
and reported), 2 for a usage error (unknown scenario, controller or preset, bad settings or
parameters, an output that cannot be written, a controller that cannot be designed), 3 when the
controller raised or broke the plugin interface during the run (one error line and its traceback on
stderr; the partial run is saved).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uavrig.cli.common import (
    CLIError,
    ControllerRaised,
    add_controller_options,
    add_rig_options,
    add_video_options,
    check_controller,
    check_output,
    check_output_dir,
    deadline_warning,
    hold_folder_lock,
    load_scenario_arg,
    out_path_arg,
    override_tag,
    parse_assignments,
    render_error,
    rig_overrides,
    rig_parameter_hint,
    scenario_with_rig,
    video_settings,
    warn,
    with_settings_file,
)
from uavrig.errors import EXIT_DIVERGED, EXIT_OK, EXIT_SAFETY_TRIP, InputError
from uavrig.files import DEFAULT_OUT, slug
from uavrig.results.tables import metrics_table


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sim`` and ``list`` subcommands."""
    p = sub.add_parser(
        "sim", help="run a scenario in closed loop with a controller",
        description="Run a scenario in closed loop with a controller: print the metrics, save the run "
                    "(series.npz, metrics.json, meta.json), and optionally the figures and a video.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name (see `uavrig list`) or a YAML file")
    add_controller_options(p, preset_default="the scenario's choice, else the controller's default")
    p.add_argument("--out", type=out_path_arg, metavar="DIR",
                   help="folder for the saved run and figures (default out/<scenario>-<controller>-<preset>)")
    p.add_argument("--plot", action="store_true", help="write states.png and inputs.png into the output folder")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object on stdout")
    add_rig_options(p)
    p.add_argument("--video", type=Path, metavar="FILE.mp4", help="render the run to an MP4 video")
    add_video_options(p, progress_flag=False)
    p.add_argument("--quiet", action="store_true", help="no progress line and no metrics table")
    p.add_argument("--shaping", metavar="NAME", choices=["none", "zv", "zvd", "ei", "min-jerk", "swing-free"],
                   help="shape the scenario's reference against load swing: none, zv, zvd, ei (input shapers tuned "
                        "to the load's pendulum mode), min-jerk (smooth moves) or swing-free (moves planned for the "
                        "load); docs/shaping.md")
    p.set_defaults(func=cmd_sim)

    lp = sub.add_parser("list", help="list the controllers (with presets) and the built-in scenarios",
                        description="List the registered controllers with their presets and the built-in scenarios.")
    lp.add_argument("--json", action="store_true", help="print the lists as JSON")
    lp.set_defaults(func=cmd_list)


def parse_settings(items: list[str]) -> dict[str, Any]:
    """``["a=1", "b.c=[1, 2]"]`` -> ``{"a": 1, "b": {"c": [1, 2]}}``: controller settings from ``--set``.

    Raises:
        CLIError: see :func:`uavrig.cli.common.parse_assignments`.

    """
    return parse_assignments(items, "--set")


def default_out(result: Any, overrides: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """out/<scenario>-<controller>-<preset>[-<overrides tag>] (the preset part left out for a controller
    without presets; the tag, see :func:`uavrig.cli.common.override_tag`, only when ``--set`` or rig
    parameters were given, so runs with different overrides do not overwrite each other).
    """
    meta = result.meta
    parts = [meta.get("scenario", "scenario"), meta.get("controller", "controller")]
    if meta.get("preset"):
        parts.append(meta["preset"])
    tag = override_tag(overrides or {})
    return DEFAULT_OUT / (slug("-".join(str(p) for p in parts)) + (f"-{tag}" if tag else ""))


def cmd_sim(args: argparse.Namespace) -> int:
    """Run ``uavrig sim``."""
    # the cheap checks first (arguments, scenario, rig parameters, output paths), then the heavy imports
    overrides = parse_settings(args.settings)
    if args.video:
        _check_video_path(args.video)
    if args.out is not None:
        check_output_dir(args.out, "--out")
    sc = scenario_with_rig(load_scenario_arg(args.scenario), args)
    check_controller(args.ctrl, args.preset)  # before the loop's modules (MuJoCo) are imported
    preset, overrides = with_settings_file(args, args.ctrl, args.preset, overrides)  # --settings FILE

    from uavrig.results.run import META_FILE, METRICS_FILE, SERIES_FILE, to_jsonable
    from uavrig.sim import run

    if args.video:
        video_settings(args)
    tty = sys.stderr.isatty()
    with contextlib.ExitStack() as held:
        if args.out is not None:  # a second run into the same folder is refused before it runs
            hold_folder_lock(held, args.out)
        try:
            if getattr(args, "shaping", None):
                from uavrig.scenario.schema import with_shaping

                sc = with_shaping(sc, args.shaping)
            given = [f"--settings {args.settings_file}"] if getattr(args, "settings_file", None) else []
            result = run(sc, args.ctrl, preset=preset, overrides=overrides or None,
                         progress=tty and not args.quiet and not args.json,
                         overrides_from=" and ".join(given + (["--set"] if args.settings else [])) or "--set")
        except InputError as exc:  # a bad scenario, controller name, parameter or setting
            hint = rig_parameter_hint(overrides)
            raise CLIError(f"{exc}" + (f" ({hint})" if hint else "")) from exc

        warn(deadline_warning(result))
        out = args.out or default_out(result, {"--set": overrides, "--param": rig_overrides(args)[0]})
        if args.out is None:
            hold_folder_lock(held, out)
        try:
            result.save(out)
        except OSError as exc:
            raise CLIError(f"cannot save the run in {out} ({exc.strerror or exc})") from exc
        files = [out / name for name in (SERIES_FILE, METRICS_FILE, META_FILE)]
        if args.plot:
            from uavrig.results import plots

            for name, fn in (("states.png", plots.plot_states), ("inputs.png", plots.plot_inputs)):
                fn([result], out / name)
                files.append(out / name)
        if not args.json and not args.quiet:
            print(metrics_table(result), flush=True)  # before the video, which takes a while
            line = settings_line(overrides, getattr(args, "settings_file", None), bool(args.settings))
            if line:
                print(line, flush=True)
        if args.video:
            files.append(_video(result, args, progress=tty and not args.quiet and not args.json))

    if args.json:
        payload = {**to_jsonable(result.metrics), "out": str(out)}
        fe = payload.get("final_error")
        if isinstance(fe, dict):  # final_error is in m (as every length in the JSON); the same in mm, named so
            payload["final_error_mm"] = {k: None if v is None else v * 1e3 for k, v in fe.items()}
        print(json.dumps(payload, allow_nan=False))
    elif not args.quiet:
        print("wrote " + ", ".join(str(f) for f in files))
    if result.meta.get("end_reason") == "controller_error":  # one line, the plugin's traceback below it: exit 3
        raise ControllerRaised(f"{result.meta.get('message', '')} (saved the partial run in {out})",
                               (result.meta.get("exception") or {}).get("traceback", ""))
    if result.diverged:
        print(f"uavrig: the run diverged: {result.meta.get('message', '')} (saved the partial run in {out})",
              file=sys.stderr)
        return EXIT_DIVERGED
    trips = int(result.metrics.get("safety_trips") or 0)
    if trips:  # completed, but only because the supervisor took over: a script sees it in the exit code
        print(f"uavrig: the travel-safety supervisor took over {trips} time(s){_first_trip(result)} "
              f"(saved the run in {out})", file=sys.stderr)
        return EXIT_SAFETY_TRIP
    return EXIT_OK


def settings_line(overrides: dict[str, Any] | None, settings_file: str | None, has_set: bool) -> str:
    """The settings a run took over its preset's, and where they came from, as one line ("" for none)."""
    if not overrides:
        return ""
    where = " and ".join(w for w, on in ((f"--settings {settings_file}", settings_file is not None),
                                         ("--set", has_set)) if on)
    text = ", ".join(f"{k}={_short(v)}" for k, v in overrides.items())
    return f"  settings over the preset ({where}; exact in meta.json): {text}"


def _short(value: Any) -> str:
    """A setting's value for a line: numbers to 4 significant digits, lists and mappings in brackets."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_short(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_short(v)}" for k, v in value.items()) + "}"
    return str(value)


def _first_trip(result: Any) -> str:
    """", first at t = T s (reason)" of a run's first supervisor trip ("" when its meta has none)."""
    trips = (result.meta.get("realism") or {}).get("trips") or []
    if not trips or not isinstance(trips[0], dict) or not isinstance(trips[0].get("t"), (int, float)):
        return ""
    return f", first at t = {trips[0]['t']:.2f} s ({trips[0].get('reason', '')})"


def _video_module() -> Any:
    """uavrig.render.video, or a clear CLIError when this installation cannot render."""
    try:
        import uavrig.render.video as video
    except ModuleNotFoundError as exc:
        if exc.name in ("uavrig.render.video", "uavrig.render.frames"):
            raise CLIError("video rendering is not available in this installation (module uavrig.render.video is "
                           "missing); run without --video") from exc
        raise CLIError(f"video rendering needs the module '{exc.name}', which is not installed") from exc
    return video


def _video(result: Any, args: argparse.Namespace, *, progress: bool) -> Path:
    video = _video_module()
    try:
        return Path(video.render_run_video(result, args.video, fps=args.fps, size=args.size, progress=progress,
                                           settings=args.render_settings))
    except RuntimeError as exc:  # e.g. no GL backend: the renderer's message says what to install
        raise render_error(exc) from exc


def _check_video_path(path: Path) -> None:
    """Fail before the run when the video file cannot be written (or this installation cannot render)."""
    _video_module()
    check_output(path, "video")


def cmd_list(args: argparse.Namespace) -> int:
    """Run ``uavrig list``."""
    from uavrig.registry import load_controller_class, registered
    from uavrig.scenario.schema import list_scenarios

    entries = registered()
    controllers = []
    for name, entry in entries.items():
        row: dict[str, Any] = {"name": name, "target": entry.target}
        try:
            cls = load_controller_class(name)
            row.update(description=cls.description, presets=list(cls.presets), default_preset=cls.default_preset)
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not hide the others
            row.update(description=f"(cannot be loaded: {exc})", presets=[], default_preset="")
        controllers.append(row)
    scenarios = [{"name": n, "description": d} for n, d in list_scenarios()]
    if args.json:
        print(json.dumps({"controllers": controllers, "scenarios": scenarios}))
        return EXIT_OK
    print("controllers (uavrig sim SCENARIO --ctrl NAME [--preset P]):")
    width = max((len(c["name"]) for c in controllers), default=4)
    for c in controllers:
        presets = ", ".join(f"{p}*" if p == c["default_preset"] else p for p in c["presets"]) or "-"
        print(f"  {c['name']:<{width}}  {c['description']}")
        print(f"  {'':<{width}}  presets: {presets}   (* default)")
    print("  or path/to/file.py:ClassName (see docs/plugins.md)")
    print("scenarios (built in; or a path to a YAML file, see docs/scenarios.md):")
    width = max((len(s["name"]) for s in scenarios), default=4)
    for s in scenarios:
        print(f"  {s['name']:<{width}}  {s['description']}")
    return EXIT_OK
