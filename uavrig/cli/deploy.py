"""Deployment subcommands: ``export-c`` (a linear design as a C99 library) and ``hil`` (serve, client)."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from uavrig.cli.common import (
    CLIError,
    add_controller_options,
    add_rig_options,
    add_settings_option,
    check_controller,
    check_output_dir,
    hold_folder_lock,
    out_arg,
    parse_assignments,
    rig_parameter_hint,
    rig_params,
    with_settings_file,
)
from uavrig.errors import EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_LINK_LOST, EXIT_OK, EXIT_USAGE, InputError
from uavrig.files import DEFAULT_OUT, slug
from uavrig.timegrid import TS_DEFAULT


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``export-c`` and ``hil``."""
    p = sub.add_parser(
        "export-c", help="write a controller as a C library (for a board): a linear design or the NMPC",
        description="Write a linear controller design (pole placement, LQR) as a C99 library: uavrig_ctrl.h/.c "
                    "(observer, integrator, anti-windup, mixer; static memory, no allocation), the design's "
                    "numbers in uavrig_ctrl_data.h, a Makefile, an example (main.c, a replay tool) and a "
                    "hardware-in-the-loop client (hil_client.c). With --ctrl nmpc: the NMPC's real-time iteration "
                    "(EKF, HPIPM's OCP QP through its C API, CasADi's generated code; buffers sized at export, "
                    "allocated once at init) as uavrig_nmpc.h/.c with the same example and HIL client, against "
                    "the casadi wheel's HPIPM and BLASFEO. Build with `make -C DIR`.")
    add_controller_options(p, ctrl_help=EXPORT_CTRL_HELP)
    add_rig_options(p)
    p.add_argument("--Ts", type=float, default=TS_DEFAULT, help="sample period [s] (default %(default)s)")
    p.add_argument("--scenario", metavar="S",
                   help="design for this scenario (built-in name or YAML): its rig parameters, sample period and "
                        "controller choices, as `uavrig sim` and `uavrig hil client` do (instead of --params/--param "
                        "and --Ts)")
    p.add_argument("--out", type=out_arg, metavar="DIR", required=True,
                   help="output folder (created; its library files replaced)")
    p.set_defaults(func=cmd_export_c)

    hil = sub.add_parser("hil", help="hardware in the loop: the plant and a controller on two ends of a UDP link",
                         description="Hardware in the loop over UDP (protocol: docs/hil.md). `hil serve` runs the "
                                     "MuJoCo plant and the scenario's sensor model; `hil client` runs a registered "
                                     "controller as the other end (the exported C library builds a hil_client too).")
    hsub = hil.add_subparsers(dest="hil_command", metavar="COMMAND")
    hil.set_defaults(func=lambda args: _hil_usage(hil))
    p = hsub.add_parser("serve", help="run the plant side of the link",
                        description="Run SCENARIO on the plant side: every Ts send the measurement, apply the "
                                    "command received (held in between). Lockstep by default (the plant waits for "
                                    "each command: reproducible); --realtime paces the plant to the wall clock. "
                                    "Exit code 0 completed, 1 diverged, 2 bad input or no client within --wait, "
                                    "4 the run ended early because the link was lost or the client said BYE, 130 "
                                    "interrupted (in both the partial run is saved, marked incomplete).")
    p.add_argument("scenario", help="built-in scenario name or YAML file")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default %(default)s)")
    p.add_argument("--port", type=int, default=9000, help="UDP port (default %(default)s; 0: any free port)")
    p.add_argument("--realtime", action="store_true", help="pace the plant to the wall clock")
    p.add_argument("--out", type=out_arg, metavar="DIR",
                   help="run folder (default out/hil-SCENARIO)")
    p.add_argument("--json", action="store_true", help="print the run's metrics (with the link's) as one JSON object")
    p.add_argument("--watchdog", type=float, default=0.1, metavar="S",
                   help="plant time without a fresh command before the failsafe [s] (default %(default)s)")
    p.add_argument("--failsafe", choices=["cut", "hover"], default="cut",
                   help="what the watchdog applies: cut (both propellers 0 N, default) or hover (hover thrust)")
    p.add_argument("--command-timeout", type=float, default=0.25, metavar="S",
                   help="lockstep: wall time to wait for each command [s] (default %(default)s)")
    p.add_argument("--resends", type=int, default=2, metavar="N",
                   help="lockstep: send a sample's measurement again up to N times, evenly through the command "
                        "timeout, while its command is missing (default %(default)s)")
    p.add_argument("--give-up", type=float, default=2.0, metavar="S",
                   help="wall time without any packet from the client, counted from its first command, that ends "
                        "the run [s] (default %(default)s)")
    p.add_argument("--wait", type=float, default=60.0, metavar="S",
                   help="wall time to wait for the client's HELLO, and then again for its first command [s] "
                        "(default %(default)s)")
    p.add_argument("--drop", type=float, default=0.0, metavar="P",
                   help="fault injection: throw away this fraction of the received commands (default 0)")
    p.set_defaults(func=cmd_hil_serve)

    p = hsub.add_parser("client", help="run a controller as the other end of the link",
                        description="Connect to `uavrig hil serve`, design the controller for the scenario the "
                                    "server names, and answer every measurement with a command. The controller is "
                                    "designed for that scenario's rig parameters (or --scenario's); the mixer's arm "
                                    "a1 comes from the server's SETUP.")
    add_controller_options(p, settings=False, set_over_file=True)
    add_settings_option(p, rig_help="Rig parameters come from the scenario (--scenario FILE to change them)")
    p.add_argument("--host", default="127.0.0.1", help="the server's address (default %(default)s)")
    p.add_argument("--port", type=int, default=9000, help="the server's UDP port (default %(default)s)")
    p.add_argument("--scenario", metavar="S", help="design for this scenario (default: the one the server names)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="wait this long for the server [s] (default %(default)s)")
    p.set_defaults(func=cmd_hil_client)


def _export_nmpc(args: argparse.Namespace, cls: Any, settings: dict[str, Any], out: Path) -> int:
    """``uavrig export-c --ctrl nmpc``: the NMPC's real-time iteration as a C library (uavrig.deploy.export_nmpc)."""
    from uavrig import sim
    from uavrig.controller import DesignModel
    from uavrig.deploy.export_c import ExportError
    from uavrig.deploy.export_nmpc import write_nmpc_library
    from uavrig.registry import RegistryError, build_controller, resolve_settings
    from uavrig.scenario import ScenarioError

    ctrl = None
    try:
        if args.scenario is not None:  # the scenario's rig, Ts and controller choices, as sim and hil client
            sc, cls, _name, preset, merged = sim.resolve(args.scenario, cls, preset=args.preset, overrides=settings)
            Ts, source = sc.Ts, f"scenario {sc.name}"
        else:
            p = rig_params(args)
            (preset, merged), Ts, source = resolve_settings(cls, args.preset, settings), args.Ts, "parameters"
        cls.check_settings(merged, Ts=Ts)  # a bad value, or a set-up that cannot be exported, before any build
        if merged.get("estimator", "ekf") != "ekf":
            raise ExportError(f"estimator '{merged['estimator']}' needs the true state, which a board does not "
                              "have: export with estimator=ekf")
        if args.scenario is not None:
            ctrl = build_controller(cls, sim.make_design(sc), preset=preset, settings=merged)
        else:
            from uavrig.model.linearize import linearize

            design = DesignModel(params=p, linear=linearize(p, Ts=Ts), Ts=Ts)
            ctrl = build_controller(cls, design, preset=preset, settings=merged)
        files = write_nmpc_library(ctrl, out, preset=ctrl.preset, source=source)
    except (RegistryError, ExportError, ScenarioError, ValueError) as exc:
        hint = rig_parameter_hint(settings)
        raise CLIError(f"{exc}" + (f" ({hint})" if hint else "")) from None
    except OSError as exc:
        raise CLIError(f"cannot write {out} ({exc.strerror or exc})") from None
    finally:
        if ctrl is not None:
            ctrl.close()
    print(f"wrote {len(files)} files to {out}/ (nmpc / {ctrl.preset or '-'}, {source}, Ts = {ctrl.design.Ts} s, "
          f"N = {ctrl.ocp.N}); build with: make -C {out}")
    return EXIT_OK


def _hil_usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return EXIT_USAGE


def _check_port(port: int, *, allow_zero: bool) -> None:
    if not (0 if allow_zero else 1) <= port <= 65535:
        raise CLIError(f"--port: expected {'0' if allow_zero else '1'}..65535, got {port}")


def cmd_hil_serve(args: argparse.Namespace) -> int:
    """``uavrig hil serve SCENARIO``."""
    import sys

    _check_port(args.port, allow_zero=True)
    for flag, value in (("--watchdog", args.watchdog), ("--command-timeout", args.command_timeout),
                        ("--give-up", args.give_up), ("--wait", args.wait)):
        if not value > 0:
            raise CLIError(f"{flag}: expected a positive number of seconds, got {value}")
    if not 0 <= args.resends <= 100:
        raise CLIError(f"--resends: expected 0..100, got {args.resends}")
    if not 0 <= args.drop < 1:
        raise CLIError(f"--drop: expected a fraction in [0, 1), got {args.drop}")
    from uavrig.scenario.schema import load_scenario

    sc = load_scenario(args.scenario)
    out = check_output_dir(args.out or DEFAULT_OUT / f"hil-{slug(sc.name)}", what="run folder", make=False)
    from uavrig.hil.server import ServeOptions

    opts = ServeOptions(host=args.host, port=args.port, realtime=args.realtime, watchdog=args.watchdog,
                        failsafe=args.failsafe, command_timeout=args.command_timeout, resends=args.resends,
                        give_up=args.give_up,
                        wait=args.wait, drop=args.drop)
    mode = "realtime" if args.realtime else "lockstep"

    def listening(port: int) -> None:
        print(f"uavrig hil: serving {sc.name} ({mode}, Ts = {sc.Ts:g} s) on udp://{args.host}:{port}; "
              f"waiting for a client", file=sys.stderr, flush=True)

    def log(text: str) -> None:
        print(f"uavrig hil: {text}", file=sys.stderr, flush=True)

    with contextlib.ExitStack() as held:  # a second server into the same --out is refused before it listens
        hold_folder_lock(held, out)
        return _serve_and_save(sc, opts, out, args, listening, log)


def _serve_and_save(sc: Any, opts: Any, out: Path, args: argparse.Namespace, listening: Callable[[int], None],
                    log: Callable[[str], None]) -> int:
    """Serve the scenario (``uavrig.hil.server.serve``), save the run into ``out``, print it; the exit code."""
    import json
    import math
    import sys

    from uavrig.hil.server import ClientQuitError, ServeInterrupted, serve
    from uavrig.results.run import to_jsonable
    from uavrig.results.tables import metrics_table

    interrupted = False
    try:
        result, _ = serve(sc, opts, on_listening=listening, log=log)
    except ServeInterrupted as exc:  # the partial run is saved below, then exit 130
        result, interrupted = exc.result, True
    except ClientQuitError as exc:  # BYE before the first COMMAND: no run took place, none is saved
        print(f"uavrig: {exc}", file=sys.stderr)
        return EXIT_LINK_LOST
    except TimeoutError as exc:  # (an OSError too: first) no client came, or it never answered
        raise CLIError(str(exc)) from None
    except OSError as exc:
        raise CLIError(f"cannot listen on {args.host}:{args.port} ({exc.strerror or exc})") from None
    try:
        result.save(out)
    except OSError as exc:
        raise CLIError(f"cannot save the run in {out} ({exc.strerror or exc})") from exc
    m = result.metrics
    reason = result.meta.get("end_reason")
    if args.json:
        print(json.dumps({**to_jsonable(m), "out": str(out)}, allow_nan=False))
    else:
        print(metrics_table(result))
        lat = m["latency_ms"]

        def ms(v: float) -> str:
            return "n/a" if v is None or not math.isfinite(v) else f"{v:.3f} ms"

        print(f"link: {m['packets_lost']} lost, {m['packets_late']} late, {m['packets_duplicate']} duplicated, "
              f"{m['packets_out_of_order']} out of order, {m['packets_bad']} bad, {m['samples_without_command']} "
              f"samples without command, {m['measurements_resent']} measurements re-sent, {m['watchdog_trips']} "
              f"watchdog trips; round trip median {ms(lat['median'])}, p99 {ms(lat['p99'])}, max {ms(lat['max'])}")
        if reason == "completed":  # otherwise the line below says where the partial run is
            print(f"saved the run in {out}")
    if reason == "completed":
        return EXIT_OK
    what = "diverged" if reason == "diverged" else "ended early"
    print(f"uavrig: the run {what}: {result.meta.get('message', reason)} (saved the partial run in {out})",
          file=sys.stderr)
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_DIVERGED if reason == "diverged" else EXIT_LINK_LOST


def cmd_hil_client(args: argparse.Namespace) -> int:
    """``uavrig hil client --ctrl NAME``."""
    import sys

    _check_port(args.port, allow_zero=False)
    settings = parse_assignments(args.settings, "--set")
    check_controller(args.ctrl, args.preset)
    preset, settings = with_settings_file(args, args.ctrl, args.preset, settings)  # --settings FILE
    from uavrig.hil.client import run_client

    try:
        report = run_client(args.ctrl, host=args.host, port=args.port, preset=preset, overrides=settings,
                            scenario=args.scenario, timeout=args.timeout)
    except ValueError as exc:  # a bad setting from the controller's own checks (uavrig's errors: by kind, in main)
        raise CLIError(str(exc)) from None
    for text in report.warnings:
        print(f"uavrig hil client: warning: {text}", file=sys.stderr)
    print(f"uavrig hil client: {report.controller} answered {report.answered} measurements of {report.scenario} "
          f"({report.end or 'ended'})", file=sys.stderr)
    return EXIT_OK


EXPORT_CTRL_HELP = "a linear controller (pole-placement, lqr, ...), nmpc, or path/to/file.py:ClassName"


def cmd_export_c(args: argparse.Namespace) -> int:
    """``uavrig export-c --ctrl NAME --out DIR``."""
    if not args.Ts > 0:
        raise CLIError(f"--Ts must be positive, got {args.Ts}")
    out = check_output_dir(args.out, what="library folder", make=False)
    settings = parse_assignments(args.settings, "--set")
    cls = check_controller(args.ctrl, args.preset)
    if args.scenario is not None and (args.rig_items or args.params):
        raise CLIError("--scenario gives the rig parameters: give --param/--params in the scenario instead")
    if cls.name == "nmpc":
        return _export_nmpc(args, cls, settings, out)
    if args.scenario is not None:
        raise CLIError("--scenario: only the NMPC export designs for a scenario; the linear export takes --params")
    p = rig_params(args)
    if not cls.implements("export"):
        raise CLIError(f"controller '{args.ctrl}' has no fixed-gain law to export as C (no export() method)")
    preset, settings = with_settings_file(args, args.ctrl, args.preset, settings)  # --settings FILE
    from uavrig.controller import DesignModel
    from uavrig.deploy.export_c import write_library
    from uavrig.model.linearize import linearize
    from uavrig.registry import build_controller

    try:
        lm = linearize(p, Ts=args.Ts)
        ctrl = build_controller(cls, DesignModel(params=p, linear=lm, Ts=args.Ts), preset=preset,
                                overrides=settings)
        files = write_library({**ctrl.export(), "params": p.to_dict()}, out)
    except (InputError, ValueError) as exc:  # a bad name, setting or gain (ValueError: a plugin's own check)
        hint = rig_parameter_hint(settings)
        raise CLIError(f"{exc}" + (f" ({hint})" if hint else "")) from None
    except OSError as exc:
        raise CLIError(f"cannot write {out} ({exc.strerror or exc})") from None
    data = ctrl.export()
    print(f"wrote {len(files)} files to {out}/ ({data['controller']} / {data['preset'] or '-'}, Ts = {args.Ts} s); "
          f"build with: make -C {out}")
    return EXIT_OK
