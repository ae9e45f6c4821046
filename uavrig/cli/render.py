"""Commands ``uavrig render``, ``uavrig compare`` and ``uavrig demo``: videos, comparisons, the demo."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from uavrig.cli.common import (
    CLIError,
    add_controller_options,
    add_rig_options,
    add_video_options,
    check_controller,
    check_output,
    check_output_dir,
    deadline_warning,
    load_scenario_arg,
    out_arg,
    parse_assignments,
    render_error,
    render_settings_from,
    rig_parameter_hint,
    scenario_with_rig,
    settings_per_controller,
    video_settings,
    warn,
    with_settings_file,
)
from uavrig.errors import EXIT_OK, InputError, OutputError

DEMO_SCENARIO = "scenario3"
DEMO_CONTROLLER = "nmpc"
DEMO_COMPARE = ("pole-placement", "lqr", "nmpc")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the render, compare and demo subcommands."""
    p = sub.add_parser("render", help="render a saved run to an MP4 video (or one frame to a PNG)",
                       description="Render a saved run (a folder written by 'uavrig sim', see its --out) to an "
                                   "H.264 MP4 at real-time speed, offscreen (EGL, else OSMesa); or one frame "
                                   "of it to an image with --png.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder of a saved run (series.npz, metrics.json, meta.json)")
    p.add_argument("--video", metavar="FILE.mp4", help="output video file")
    p.add_argument("--png", metavar="FILE.png", help="write the frame at time --at to this image instead")
    p.add_argument("--at", type=float, default=0.0, metavar="T", help="time of the --png frame [s] (default 0)")
    add_video_options(p, png=True)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("compare", help="compare controllers on a scenario (figures, metrics table, video)",
                       description="Run each controller on the scenario (or reuse matching saved runs in "
                                   "OUT/runs) and write the states and inputs figures with all controllers "
                                   "overlaid, a metrics table (markdown and JSON) and, with --video, a "
                                   "side-by-side video.")
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or YAML file")
    add_controller_options(p, several=True)
    p.add_argument("--out", type=out_arg, metavar="DIR", help="output folder (default out/compare_<scenario>)")
    p.add_argument("--video", action="store_true", help="also render a side-by-side video")
    p.add_argument("--fresh", "--rerun", dest="fresh", action="store_true",
                   help="run every controller again (and render the video again), even if saved ones match")
    add_rig_options(p)
    add_video_options(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("demo", help="the main job: scenario 3 with NMPC (metrics, plots, video) and a comparison",
                       description=f"Run {DEMO_SCENARIO} with {DEMO_CONTROLLER} (metrics printed and saved, "
                                   f"states and inputs figures, video), then compare {', '.join(DEMO_COMPARE)} "
                                   f"on {DEMO_SCENARIO} (figures and metrics table), all in one folder.")
    p.add_argument("--out", type=out_arg, metavar="DIR", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--no-video", action="store_true", help="skip the video")
    p.add_argument("--fresh", "--rerun", dest="fresh", action="store_true",
                   help="run again (and render the video again), even if saved ones match")
    add_rig_options(p)
    add_video_options(p)
    p.set_defaults(func=cmd_demo)


def cmd_render(args: argparse.Namespace) -> int:
    """``uavrig render RUN_DIR --video FILE.mp4``."""
    if not args.video and not args.png:
        raise CLIError("give --video FILE.mp4 or --png FILE.png")
    if args.png:
        check_output(args.png, "image", what="image")
    elif args.at != 0.0:
        raise CLIError("--at T is the time of the --png frame; give --png FILE.png with it")
    if args.video:
        check_output(args.video, "video", what="video")

    from uavrig.render.frames import render_run_frame
    from uavrig.render.video import render_run_video
    from uavrig.results.run import RunResult

    video_settings(args)
    result = _load_run(RunResult, args.run_dir)
    if args.png:
        _check_at(args.at, result, args.run_dir)
    try:
        if args.png:
            size = args.size if args.size_given else (640, 480)
            frame_settings = render_settings_from(args, antialias=max(args.antialias, 4))
            try:
                print(f"image: {render_run_frame(result, args.png, t=args.at, size=size, settings=frame_settings)}")
            except ValueError as exc:  # --at outside the run
                raise CLIError(f"--at {args.at:g}: {exc}") from exc
        if args.video:
            path = render_run_video(result, args.video, fps=args.fps, size=args.size,
                                    progress=not args.no_progress, settings=args.render_settings)
            print(f"video: {path}")
    except OutputError as exc:  # no GL backend (what to install), a failed render, an unwritable file
        raise render_error(exc) from exc
    return EXIT_OK


def _load_run(run_cls: Any, run_dir: str) -> Any:
    """The saved run in ``run_dir``, or a CLIError naming the folder and what is wrong with it."""
    import zipfile

    if not Path(run_dir).is_dir():
        raise CLIError(f"{run_dir}: no such folder (give a folder written by 'uavrig sim', see its --out)")
    try:
        return run_cls.load(run_dir)
    except FileNotFoundError as exc:
        raise CLIError(str(exc)) from exc
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        # json.JSONDecodeError is a ValueError; a truncated series.npz raises BadZipFile or EOFError
        raise CLIError(f"{run_dir}: not a readable saved run ({type(exc).__name__}: {exc})") from exc


def _check_at(at: float, result: Any, run_dir: str) -> None:
    """Refuse a ``--at`` outside the saved run (rather than showing its first or last frame instead)."""
    end = float(result.t_fine[-1]) if len(result.t_fine) else 0.0
    if not 0.0 <= at <= end + 1e-9:
        raise CLIError(f"--at {at:g}: outside the run in {run_dir}, which covers 0 to {end:g} s")


def _controllers(text: str) -> list[str]:
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise CLIError("--ctrl needs at least one controller name")
    if len(set(names)) != len(names):
        raise CLIError(f"--ctrl lists a controller twice: {text}")
    return names


def _run_compare(sc: Any, ctrls: list[str], out: Path, args: argparse.Namespace, *, video: bool,
                 runs_dir: Path | None = None, settings: dict[str, dict[str, Any]] | None = None,
                 presets: dict[str, str | None] | None = None) -> Any:
    from uavrig.results.compare import compare

    try:
        return compare(sc, ctrls, out, runs_dir=runs_dir, video=video, fps=args.fps, size=args.size,
                       fresh=args.fresh, progress=not args.no_progress and sys.stderr.isatty(), log=print,
                       render_settings=args.render_settings, settings=settings, presets=presets)
    except InputError as exc:  # a bad controller name, preset or setting
        hint = rig_parameter_hint({k: v for s in (settings or {}).values() for k, v in s.items()})
        raise CLIError(f"{exc}" + (f" ({hint})" if hint else "")) from exc
    except OutputError as exc:  # no GL backend (what to install), a failed render, an unwritable file
        raise render_error(exc) from exc


def _settings_file_for(args: argparse.Namespace, ctrls: list[str], classes: dict[str, Any],
                       settings: dict[str, dict[str, Any]]) -> dict[str, str | None]:
    """``--settings FILE`` of ``compare``: its controller (one of --ctrl) takes the file's preset and settings,
    ``--set`` over them (``settings`` updated in place). Returns the presets by controller.
    """
    if getattr(args, "settings_file", None) is None:
        return {}
    from uavrig.registry import SettingsFileError, load_settings_file

    try:
        sf = load_settings_file(args.settings_file)
    except SettingsFileError as exc:
        raise CLIError(f"--settings: {exc}") from None
    takers = [c for c in ctrls if sf.controller in (c, classes[c].name)]
    if not takers:
        raise CLIError(f"--settings {args.settings_file}: the settings are for '{sf.controller}', which --ctrl "
                       f"does not name ({', '.join(ctrls)})")
    _preset, merged = with_settings_file(args, takers[0], None, settings[takers[0]])
    settings[takers[0]] = merged
    return {takers[0]: sf.preset}


def cmd_compare(args: argparse.Namespace) -> int:
    """``uavrig compare SCENARIO --ctrl A,B,... [--out DIR] [--video]``."""
    ctrls = _controllers(args.ctrl)
    given = parse_assignments(args.settings, "--set")
    sc = scenario_with_rig(load_scenario_arg(args.scenario), args)
    from uavrig.files import DEFAULT_OUT, slug

    classes = {name: check_controller(name) for name in ctrls}
    settings = settings_per_controller(given, classes)
    presets = _settings_file_for(args, ctrls, classes, settings)
    out = check_output_dir(Path(args.out) if args.out else DEFAULT_OUT / f"compare_{slug(sc.name)}")
    video_settings(args)
    res = _run_compare(sc, ctrls, out, args, video=args.video, settings=settings, presets=presets)
    for r in res.results:
        warn(deadline_warning(r))
    print()
    print(res.table_md.read_text())
    print("wrote:")
    for f in res.files():
        print(f"  {f}")
    return EXIT_OK


def cmd_demo(args: argparse.Namespace) -> int:
    """``uavrig demo [--out DIR] [--no-video]``: scenario 3 with NMPC, then the comparison."""
    out = check_output_dir(Path(args.out))
    sc = scenario_with_rig(load_scenario_arg(DEMO_SCENARIO), args)

    from uavrig.files import folder_lock, slug

    video_settings(args)
    runs_dir = out / "runs"
    stem = f"{slug(sc.name)}_{slug(DEMO_CONTROLLER)}"
    progress = not args.no_progress and sys.stderr.isatty()

    print(f"[1/2] {sc.name} with {DEMO_CONTROLLER}")
    with folder_lock(out):  # an OutputLockError when another run writes into this folder (naming its pid)
        return _demo(sc, out, runs_dir, stem, args, progress)


def _demo(sc: Any, out: Path, runs_dir: Path, stem: str, args: argparse.Namespace, progress: bool) -> int:
    from uavrig.files import atomic_write_text
    from uavrig.render.frames import run_label
    from uavrig.results import plots
    from uavrig.results.compare import run_or_reuse
    from uavrig.results.run import to_jsonable
    from uavrig.results.tables import metrics_table

    result, _ = run_or_reuse(sc, DEMO_CONTROLLER, runs_dir / stem, fresh=args.fresh, progress=progress,
                             log=lambda line: print(f"  {line}"))
    warn(deadline_warning(result))
    print(metrics_table(result))
    metrics_file = atomic_write_text(out / f"{stem}_metrics.json",
                                     json.dumps(to_jsonable(result.metrics), indent=2, allow_nan=False) + "\n")
    title = f"{sc.name}: {run_label(result.meta)}"  # as the comparison's figures and the video tiles
    written = [metrics_file, out / f"{stem}_states.png", out / f"{stem}_inputs.png"]
    plots.plot_states([result], written[1], title=title)
    plots.plot_inputs([result], written[2], title=title)
    if not args.no_video:
        from uavrig.render import video

        path = out / f"{stem}.mp4"
        stamp = video.video_fingerprint([result], fps=args.fps, size=args.size, settings=args.render_settings)
        if not args.fresh and video.video_is_current(path, stamp):
            print(f"  video: reused {path} (same run and render settings)")
        else:
            try:
                video.render_run_video(result, path, fps=args.fps, size=args.size, progress=progress,
                                       settings=args.render_settings)
            except OutputError as exc:
                raise render_error(exc) from exc
        written.append(path)

    print(f"[2/2] comparison on {sc.name}: {', '.join(DEMO_COMPARE)}")
    res = _run_compare(sc, list(DEMO_COMPARE), out, args, video=False, runs_dir=runs_dir)
    print()
    print(res.table_md.read_text())
    print(f"demo output in {out}/:")
    for f in written + res.files():
        print(f"  {f}")
    print(f"  saved runs: {runs_dir}/ (render one again with: uavrig render {runs_dir / stem} --video FILE.mp4)")
    return EXIT_OK
