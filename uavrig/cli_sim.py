"""``uavrig sim`` (one closed-loop run: metrics, saved run, figures, video) and ``uavrig list``.

Exit codes of ``sim``: 0 when the run completed, 1 when it diverged (the partial run is still saved
and reported), 2 for a usage error (unknown scenario, controller or preset, bad settings, a controller
that cannot be designed), 3 when the controller raised or broke the plugin interface during the run
(its traceback and one error line on stderr; the partial run is saved).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

from uavrig.cli import CLIError
from uavrig.cli_render import fps_arg, size_arg

DEFAULT_OUT = Path("out")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sim`` and ``list`` subcommands."""
    p = sub.add_parser(
        "sim", help="run a scenario in closed loop with a controller",
        description="Run a scenario in closed loop with a controller: print the metrics, save the run "
                    "(series.npz, metrics.json, meta.json), and optionally the figures and a video.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name (see `uavrig list`) or a YAML file")
    p.add_argument("--ctrl", required=True, metavar="NAME",
                   help="controller: a registered name (pole-placement, lqr, nmpc, ...) or path/to/file.py:ClassName")
    p.add_argument("--preset", metavar="P", help="controller preset (default: the scenario's choice, else the "
                                                 "controller's default)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="folder for the saved run and figures (default out/<scenario>-<controller>-<preset>)")
    p.add_argument("--plot", action="store_true", help="write states.png and inputs.png into the output folder")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object on stdout")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="override a controller setting (value read as YAML; dotted keys for nested settings); "
                        "repeatable")
    p.add_argument("--video", type=Path, metavar="FILE.mp4", help="render the run to an MP4 video")
    p.add_argument("--fps", type=fps_arg, default=30.0, help="video frames per second (default 30)")
    p.add_argument("--size", type=size_arg, default=(1280, 720), metavar="WxH", help="video size (default 1280x720)")
    p.add_argument("--quiet", action="store_true", help="no progress line and no metrics table")
    p.set_defaults(func=cmd_sim)

    lp = sub.add_parser("list", help="list the controllers (with presets) and the built-in scenarios",
                        description="List the registered controllers with their presets and the built-in scenarios.")
    lp.add_argument("--json", action="store_true", help="print the lists as JSON")
    lp.set_defaults(func=cmd_list)


def parse_settings(items: list[str]) -> dict[str, Any]:
    """``["a=1", "b.c=[1, 2]"]`` -> ``{"a": 1, "b": {"c": [1, 2]}}`` (values read as YAML).

    Raises:
        CLIError: an item without ``=`` or with an empty key, or a value that is not valid YAML.

    """
    import yaml

    from uavrig.params import yaml_problem

    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise CLIError(f"--set expects KEY=VALUE (e.g. --set r=0.5 or --set solver.max_iter=3), got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise CLIError(f"--set {key}: the value {text!r} is not valid YAML ({yaml_problem(exc)})") from exc
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise CLIError(f"--set {key}: '{part}' was already given a value")
            node = child
        node[parts[-1]] = value
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "-", text).strip("-") or "run"


def default_out(result: Any) -> Path:
    """out/<scenario>-<controller>-<preset> (the preset part left out for a controller without presets)."""
    meta = result.meta
    parts = [meta.get("scenario", "scenario"), meta.get("controller", "controller")]
    if meta.get("preset"):
        parts.append(meta["preset"])
    return DEFAULT_OUT / _slug("-".join(str(p) for p in parts))


def cmd_sim(args: argparse.Namespace) -> int:
    """Run ``uavrig sim``."""
    from uavrig.params import ParamsError
    from uavrig.registry import RegistryError
    from uavrig.results import META_FILE, METRICS_FILE, SERIES_FILE, to_jsonable
    from uavrig.scenario import ScenarioError
    from uavrig.sim import ControllerContractError, ControllerSetupError, run

    overrides = parse_settings(args.settings)
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise CLIError(f"--out {args.out}: exists and is not a folder")
    if args.video:
        _check_video_path(args.video)
    tty = sys.stderr.isatty()
    try:
        result = run(args.scenario, args.ctrl, preset=args.preset, overrides=overrides or None,
                     progress=tty and not args.quiet)
    except (ScenarioError, RegistryError, ParamsError, ControllerSetupError, ControllerContractError) as exc:
        raise CLIError(str(exc)) from exc

    out = args.out or default_out(result)
    try:
        result.save(out)
    except OSError as exc:
        raise CLIError(f"cannot save the run in {out} ({exc.strerror or exc})") from exc
    files = [out / name for name in (SERIES_FILE, METRICS_FILE, META_FILE)]
    if args.plot:
        from uavrig import plots

        files.append(plots.plot_states([result], out / "states.png"))
        files.append(plots.plot_inputs([result], out / "inputs.png"))
    if args.video:
        files.append(_video(result, args, progress=tty and not args.quiet))

    if args.json:
        payload = {**to_jsonable(result.metrics), "out": str(out)}
        print(json.dumps(payload, allow_nan=False))
    elif not args.quiet:
        print(metrics_table(result))
        print("wrote " + ", ".join(str(f) for f in files))
    if result.meta.get("end_reason") == "controller_error":
        print(result.meta.get("exception", {}).get("traceback", ""), end="", file=sys.stderr)
        print(f"uavrig: error: {result.meta.get('message', '')} (saved the partial run in {out})", file=sys.stderr)
        return 3
    if result.diverged:
        print(f"uavrig: the run diverged: {result.meta.get('message', '')} (saved the partial run in {out})",
              file=sys.stderr)
        return 1
    return 0


def _video_module() -> Any:
    """uavrig.video, or a clear CLIError when this installation cannot render."""
    try:
        import uavrig.video as video
    except ModuleNotFoundError as exc:
        if exc.name in ("uavrig.video", "uavrig.render"):
            raise CLIError("video rendering is not available in this installation (module uavrig.video is "
                           "missing); run without --video") from exc
        raise CLIError(f"video rendering needs the module '{exc.name}', which is not installed") from exc
    return video


def _video(result: Any, args: argparse.Namespace, *, progress: bool) -> Path:
    from uavrig.cli_render import render_error

    video = _video_module()
    try:
        return Path(video.render_run_video(result, args.video, fps=args.fps, size=args.size, progress=progress))
    except RuntimeError as exc:  # e.g. no GL backend: the renderer's message says what to install
        raise render_error(exc) from exc


def _check_video_path(path: Path) -> None:
    """Fail before the run when the video file cannot be written."""
    from uavrig.cli_render import render_error
    from uavrig.outputs import check_writable

    _video_module()
    try:
        check_writable(path, kinds="video")
    except RuntimeError as exc:
        raise render_error(exc) from exc


def _f(v: Any, fmt: str = ".3f", unit: str = "", scale: float = 1.0) -> str:
    return "-" if v is None else f"{v * scale:{fmt}}{unit}"


def metrics_table(result: Any) -> str:
    """A compact human-readable table of a run's metrics."""
    from uavrig.render import run_label

    m, meta = result.metrics, result.meta
    lines = []
    head = (f"{meta.get('scenario')}  |  {run_label(meta)}  |  "
            f"{m.get('simulated_time', 0):.2f} of {meta.get('duration', 0):g} s, Ts {meta.get('Ts'):g} s  |  "
            f"estimator: {meta.get('estimator')}")
    lines.append(head)
    if m.get("diverged"):
        lines.append(f"DIVERGED: {meta.get('message', '')}")
    lines.append(f"  {'':<22}{'x':>12}{'y':>12}")
    rows = (
        ("final error", "final_error", ".2f", " mm", 1e3),
        ("settling time (2 %)", "settling_time", ".2f", " s", 1.0),
        ("rise time (10-90 %)", "rise_time", ".2f", " s", 1.0),
        ("overshoot", "overshoot_pct", ".1f", " %", 1.0),
    )
    for label, key, fmt, unit, scale in rows:
        v = m.get(key) or {}
        cells = []
        for ax in ("x", "y"):
            val = v.get(ax)
            if key == "settling_time" and val is None and m.get("step", {}).get(ax) is not None:
                cells.append("not settled")
            else:
                cells.append(_f(val, fmt, unit, scale))
        lines.append(f"  {label:<22}{cells[0]:>12}{cells[1]:>12}")
    lines.append(f"  max |theta| {_f(m.get('max_abs_theta'), '.3f', ' rad')}, max |phi| "
                 f"{_f(m.get('max_abs_phi'), '.3f', ' rad')}, "
                 f"residual swing {_f(m.get('residual_swing'), '.4f', ' rad')}")
    lines.append(f"  peak T {_f(m.get('peak_T'), '.1f', ' N')} (commanded {_f(m.get('peak_T_cmd'), '.1f', ' N')}), "
                 f"peak |M| {_f(m.get('peak_abs_M'), '.2f', ' N m')} (commanded "
                 f"{_f(m.get('peak_abs_M_cmd'), '.2f', ' N m')})")
    eff = m.get("control_effort") or {}
    lines.append(f"  control effort T {_f(eff.get('T'), '.2f', ' N^2 s')}, M {_f(eff.get('M'), '.4f', ' N^2 m^2 s')}")
    lines.append(f"  motor saturated {_f(m.get('saturated_fraction'), '.1f', ' %', 100)} of samples, outside eq. 64 "
                 f"bounds {_f(m.get('outside_bounds_fraction'), '.1f', ' %', 100)}, travel-limit steps "
                 f"{m.get('travel_limit_steps', 0)}")
    ct = m.get("compute_time_ms") or {}
    lines.append(f"  controller step time median {_f(ct.get('median'), '.3f', ' ms')}, p95 "
                 f"{_f(ct.get('p95'), '.3f', ' ms')}, max {_f(ct.get('max'), '.3f', ' ms')}")
    if "solve_time_ms" in m:
        st = m["solve_time_ms"]
        lines.append(f"  solver time median {_f(st.get('median'), '.3f', ' ms')}, p95 {_f(st.get('p95'), '.3f', ' ms')}"
                     f", max {_f(st.get('max'), '.3f', ' ms')}")
    extra = [f"{k.replace('_', ' ')} {m[k]}" for k in ("solver_failures", "budget_overruns") if k in m]
    if "iterations" in m:
        extra.append(f"iterations median {_f(m['iterations'].get('median'), '.0f')}, "
                     f"max {_f(m['iterations'].get('max'), '.0f')}")
    if extra:
        lines.append("  " + ", ".join(extra))
    return "\n".join(lines)


def cmd_list(args: argparse.Namespace) -> int:
    """Run ``uavrig list``."""
    from uavrig.registry import RegistryError, load_controller_class, registered
    from uavrig.scenario import list_scenarios

    try:
        entries = registered()
    except RegistryError as exc:
        raise CLIError(str(exc)) from exc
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
        return 0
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
    return 0
