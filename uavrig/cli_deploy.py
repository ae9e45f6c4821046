"""Deployment subcommands: ``export-c`` (a linear design as a C99 library) and ``hil`` (serve, client)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uavrig.cli import CLIError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``export-c`` and ``hil``."""
    p = sub.add_parser(
        "export-c", help="write a linear design as a self-contained C99 library (for a board)",
        description="Write a linear controller design (pole placement, LQR) as a C99 library: uavrig_ctrl.h/.c "
                    "(observer, integrator, anti-windup, mixer; static memory, no allocation), the design's "
                    "numbers in uavrig_ctrl_data.h, a Makefile, an example (main.c, a replay tool) and a "
                    "hardware-in-the-loop client (hil_client.c). Build with `make -C DIR`.")
    p.add_argument("--ctrl", metavar="NAME", required=True, help="a linear controller (pole-placement, lqr, ...)")
    p.add_argument("--preset", metavar="P", help="preset (default: the controller's default)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="settings",
                   help="override a controller setting, e.g. --set anti_windup=none (repeatable)")
    p.add_argument("--params", metavar="FILE", help="YAML file of rig parameter overrides")
    p.add_argument("--Ts", type=float, default=0.05, help="sample period [s] (default %(default)s)")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder (created; replaced if it exists)")
    p.set_defaults(func=cmd_export_c)


def cmd_export_c(args: argparse.Namespace) -> int:
    """``uavrig export-c --ctrl NAME --out DIR``."""
    from uavrig.cli_sim import parse_settings

    if not args.Ts > 0:
        raise CLIError(f"--Ts must be positive, got {args.Ts}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out {out}: exists and is not a folder")
    settings = parse_settings(args.settings)
    from uavrig.controller import DesignModel
    from uavrig.deploy.export_c import ExportError, write_library
    from uavrig.linearize import linearize
    from uavrig.params import Params, ParamsError
    from uavrig.registry import RegistryError, build_controller, load_controller_class

    try:
        p = Params.from_yaml(args.params) if args.params else Params()
    except ParamsError as exc:
        raise CLIError(str(exc)) from None
    try:
        cls = load_controller_class(args.ctrl)
        if not callable(getattr(cls, "export", None)):
            raise CLIError(f"controller '{args.ctrl}' has no fixed-gain law to export as C (no export() method)")
        lm = linearize(p, Ts=args.Ts)
        ctrl = build_controller(cls, DesignModel(params=p, linear=lm, Ts=args.Ts), preset=args.preset,
                                overrides=settings)
        files = write_library({**ctrl.export(), "params": p.to_dict()}, out)
    except (RegistryError, ExportError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    except OSError as exc:
        raise CLIError(f"cannot write {out} ({exc.strerror or exc})") from None
    data = ctrl.export()
    print(f"wrote {len(files)} files to {out}/ ({data['controller']} / {data['preset'] or '-'}, Ts = {args.Ts} s); "
          f"build with: make -C {out}")
    return 0
