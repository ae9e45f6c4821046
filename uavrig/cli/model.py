"""Model subcommands: ``check``, ``analyze``, ``sim-free``, ``export-model``, ``export-controller``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavrig.cli.common import (
    LINEAR_CTRL_HELP,
    CLIError,
    add_controller_options,
    add_rig_options,
    check_controller,
    check_output,
    rig_params,
    with_settings_file,
)
from uavrig.errors import EXIT_DIVERGED, EXIT_OK
from uavrig.timegrid import INTEGRATOR_DEFAULT, INTEGRATORS, PHYSICS_TIMESTEP_DEFAULT, TS_DEFAULT

if TYPE_CHECKING:
    import numpy as np

    from uavrig.params import Params


def add_params_args(p: argparse.ArgumentParser) -> None:
    """``--params FILE``, ``--param KEY=VALUE`` and its older spelling ``--set KEY=VALUE`` (rig parameters)."""
    add_rig_options(p, set_alias=True)


def params_from_args(args: argparse.Namespace) -> Params:
    """Params from ``--params`` and ``--param``/``--set``; a bad file or value becomes a CLIError naming it."""
    return rig_params(args)


def _physics_args(p: argparse.ArgumentParser) -> None:
    # uavrig.timegrid holds the defaults and names without importing MuJoCo.
    p.add_argument("--timestep", type=float, default=PHYSICS_TIMESTEP_DEFAULT,
                   help="MuJoCo physics step [s] (default %(default)s)")
    p.add_argument("--integrator", default=INTEGRATOR_DEFAULT,
                   help=f"MuJoCo integrator: {', '.join(INTEGRATORS)} (default %(default)s)")


def _check_physics(args: argparse.Namespace) -> None:
    if args.integrator not in INTEGRATORS:
        raise CLIError(f"--integrator: expected one of {sorted(INTEGRATORS)}, got '{args.integrator}'")
    if not args.timestep > 0:
        raise CLIError(f"--timestep must be positive, got {args.timestep}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the model subcommands."""
    p = sub.add_parser("check", help="cross-check the MuJoCo plant against the analytic model",
                       description="Cross-check the MuJoCo plant against the analytic model; exits 1 if any row fails.")
    add_params_args(p)
    _physics_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("analyze", help="linearize about hover and analyse the model (or a controller's closed loop)",
                       description="Print A_c, B_c, C_c, A_d, B_d, eigenvalues, Schur test, reachability and "
                                   "observability ranks; with --ctrl, the designed closed-loop and observer poles; "
                                   "with --margins, the design's stability margins at the plant input "
                                   "(docs/robust.md).")
    add_params_args(p)
    p.add_argument("--source", choices=["mujoco", "analytic"], default="mujoco",
                   help="linearize the MuJoCo model (default) or the analytic model")
    p.add_argument("--Ts", type=float, default=None,
                   help=f"sample period [s] of the discrete model (default: the scenario's, else {TS_DEFAULT})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write the pole map (PNG/SVG/PDF)")
    add_controller_options(p, required=False, settings=False,
                           ctrl_help="also show the closed-loop poles of a linear controller design")
    p.add_argument("--margins", action="store_true",
                   help="with --ctrl: gain, phase, disk and delay margins of the loop broken at the plant input, "
                        "each motor and both at once (pole-placement, lqr, and nmpc linearized at hover)")
    p.add_argument("--scenario", metavar="SCENARIO",
                   help="the rig to analyse: a scenario's parameters (--param applies over them) and its nominal "
                        "latency (motor lag, delays), which the margins' plant has and a design with "
                        "'latency: scenario' is made for (default: the --params rig, no latency)")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("sim-free", help="simulate and plot the free response (thesis Fig. 10)",
                       description="Free response at hover thrust from an initial pendulum angle; plots the "
                                   "MuJoCo plant and the analytic model over each other.")
    add_params_args(p)
    _physics_args(p)
    p.add_argument("--phi0", type=float, default=0.2, help="initial pendulum angle [rad] (default %(default)s)")
    p.add_argument("--duration", type=float, default=10.0, help="duration [s] (default %(default)s)")
    p.add_argument("--plot", metavar="FILE", default="out/free_response.png", help="figure file (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the final state and the limit events as JSON")
    p.set_defaults(func=cmd_sim_free)

    p = sub.add_parser("export-controller", help="write a linear design's gains and loop law as JSON (for hardware)",
                       description="Write everything a real-time loop needs to run a linear design without "
                                   "uavrig: the discrete model, K, the observer gains, hover input, motor data "
                                   "and the loop law, as one JSON file.")
    add_params_args(p)
    p.add_argument("file", help="output .json file")
    add_controller_options(p, settings=False, ctrl_help=LINEAR_CTRL_HELP)
    p.add_argument("--Ts", type=float, default=TS_DEFAULT, help="sample period [s] (default %(default)s)")
    p.set_defaults(func=cmd_export_controller)

    p = sub.add_parser("export-model", help="write the compiled MJCF for the given parameters (for MuJoCo's viewer)",
                       description="Write the MuJoCo model (MJCF XML) of the rig with the given parameters applied, "
                                   "compiled once to check it, with the scene (floor, light, cameras) unless "
                                   "--rig-only; open it with MuJoCo's viewer (python -m mujoco.viewer).")
    add_params_args(p)
    p.add_argument("file", help="output .xml file")
    p.add_argument("--rig-only", action="store_true", help="the rig without the scene")
    p.set_defaults(func=cmd_export_model)


def cmd_check(args: argparse.Namespace) -> int:
    """``uavrig check``."""
    p = params_from_args(args)
    _check_physics(args)
    from uavrig.model.crosscheck import run_check

    if not args.json:
        print("running the cross-check (about 5 s) ...", file=sys.stderr)
    report = run_check(p, timestep=args.timestep, integrator=args.integrator)
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        print(report.table())
    return EXIT_OK if report.passed else EXIT_DIVERGED


def _matrix_text(name: str, m: np.ndarray) -> str:
    import numpy as np

    rows = ["  [" + " ".join(f"{v:9.4f}" for v in row) + "]" for row in np.atleast_2d(m)]
    return f"{name} =\n" + "\n".join(rows)


def _linear_class(args: argparse.Namespace, method: str, lacks: str) -> Any:
    """The class of ``--ctrl`` with its ``--preset`` checked (before any design work); a CLIError when it
    is unknown, has no such preset or has no ``method``.

    ``lacks`` says what such a controller does not have (the message reads "controller 'X' has no
    <lacks> (no <method>() method)").
    """
    cls = check_controller(args.ctrl, args.preset)
    if not cls.implements(method):
        raise CLIError(f"controller '{args.ctrl}' has no {lacks} (no {method}() method)")
    with_settings_file(args, args.ctrl, args.preset, None)  # a bad --settings FILE before any design work
    return cls


def _linear_design(args: argparse.Namespace, cls: Any, p: Params, lm: Any, latency: Any = None) -> Any:
    """The controller class ``cls`` (see :func:`_linear_class`) with ``--preset`` designed on ``lm`` (and the
    scenario's ``latency``, for a design with ``latency: scenario``).
    """
    from uavrig.controller import DesignModel
    from uavrig.registry import build_controller

    try:
        preset, overrides = with_settings_file(args, args.ctrl, args.preset, None)  # --settings FILE
        return build_controller(cls, DesignModel(params=p, linear=lm, Ts=lm.Ts, latency=latency), preset=preset,
                                overrides=overrides or None)
    except ValueError as exc:  # a plugin's own check (uavrig's errors: by kind, in main)
        raise CLIError(str(exc)) from None


def _controller_poles(args: argparse.Namespace, cls: Any, p: Params, lm: Any,
                      latency: Any = None) -> tuple[str, dict[str, np.ndarray]]:
    import numpy as np

    ctrl = _linear_design(args, cls, p, lm, latency)
    label = f"{args.ctrl} / {ctrl.preset or '-'}"
    return label, {k: np.asarray(v) for k, v in ctrl.poles().items()}


def _margins_class(args: argparse.Namespace) -> Any:
    """The class of ``--ctrl`` for ``--margins`` (a linear law or the NMPC), checked before any work."""
    cls = check_controller(args.ctrl, args.preset)
    if not (cls.implements("feedback_law") or cls.name == "nmpc"):
        raise CLIError(f"controller '{args.ctrl}' has no linear loop to analyse for --margins "
                       "(no feedback_law() method, and it is not the NMPC)")
    return cls


def _analyze_rig(args: argparse.Namespace) -> tuple[Any, Any, float]:
    """(params, scenario or None, Ts) of ``uavrig analyze``: ``--scenario`` with ``--param`` over it, else
    the ``--params`` rig; Ts from ``--Ts``, else the scenario's, else the default.
    """
    from uavrig.cli.common import load_scenario_arg, scenario_with_rig

    if args.scenario is not None:
        if not str(args.scenario).strip():
            raise CLIError("--scenario: an empty name (give a built-in scenario or a YAML file, or leave the flag out)")
        sc = scenario_with_rig(load_scenario_arg(args.scenario), args)
        Ts = sc.Ts if args.Ts is None else args.Ts
        return sc.params, sc, Ts
    return params_from_args(args), None, TS_DEFAULT if args.Ts is None else args.Ts


def _margins_latency(sc: Any) -> dict[str, float]:
    """The nominal latency a scenario declares (motor lag, command and measurement delay) [s]."""
    from uavrig.realism.rig import realism_of

    rz = realism_of(sc)
    return {"motor_tau": rz.motor_tau, "command_delay": rz.command_delay, "measurement_delay": rz.measurement_delay}


def _margins_report(args: argparse.Namespace, cls: Any, p: Params, sc: Any, lm: Any) -> dict[str, Any]:
    """The ``margins`` object of ``uavrig analyze --margins`` (see docs/robust.md)."""
    from uavrig.controller import DesignModel
    from uavrig.margins.analysis import LOOPS, margins
    from uavrig.margins.designs import feedback_law
    from uavrig.progress import Progress
    from uavrig.registry import RegistryError

    latency = None if sc is None else _margins_latency(sc)
    design = DesignModel(params=p, linear=lm, Ts=lm.Ts, latency=latency)
    preset, overrides = with_settings_file(args, args.ctrl, args.preset, None)  # --settings FILE
    try:
        preset, law, how = feedback_law(cls, design, preset, overrides or None)
    except (RegistryError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    with Progress(total=len(LOOPS), label=f"margins {args.ctrl} / {preset or '-'}", unit="loop",
                  enabled=not args.json) as bar:
        loops = margins(law, lm.A_c, lm.B_c, lm.C_d, a1=p.a1, latency=latency,
                        on_loop=lambda i: bar.update(i + 1))
    return {
        "controller": args.ctrl, "preset": preset, "law": how,
        "settings": dict(overrides or {}),  # the settings over the preset (from --settings FILE)
        "plant": {"scenario": None if sc is None else sc.name, "source": lm.source, "Ts": lm.Ts,
                  "latency": latency or {"motor_tau": 0.0, "command_delay": 0.0, "measurement_delay": 0.0}},
        "loops": loops,
    }


def _margins_text(report: dict[str, Any]) -> str:
    """The margins as a table (one row per loop)."""
    lat = report["plant"]["latency"]
    head = (f"Margins at the plant input: {report['controller']} / {report['preset'] or '-'} ({report['law']}); "
            f"rig: {report['plant']['scenario'] or 'the --params rig'}, motor lag {1e3 * lat['motor_tau']:g} ms, "
            f"command delay {1e3 * lat['command_delay']:g} ms, measurement delay "
            f"{1e3 * lat['measurement_delay']:g} ms")
    rows = [head]
    if report.get("settings"):
        rows.append("settings over the preset: " + ", ".join(f"{k}={v}" for k, v in report["settings"].items()))
    rows += ["", f"{'loop':<12} {'gain [dB]':>10} {'phase [deg]':>12} {'disk':>7} {'delay [ms]':>11}"]

    def cell(v: Any, fmt: str) -> str:
        return "inf" if v is None else format(v, fmt)

    for name, m in report["loops"].items():
        if not m.get("stable", True):
            rows.append(f"{name:<12} unstable nominal loop (spectral radius {m['spectral_radius']:.4f})")
            continue
        rows.append(f"{name:<12} {cell(m['gain_margin_db'], '10.2f')} {cell(m['phase_margin_deg'], '12.1f')} "
                    f"{cell(m['disk_margin'], '7.3f')} {cell(m['delay_margin_ms'], '11.1f')}")
    return "\n".join(rows)


def cmd_analyze(args: argparse.Namespace) -> int:
    """``uavrig analyze``."""
    import numpy as np

    if args.Ts is not None and not args.Ts > 0:
        raise CLIError(f"--Ts must be positive, got {args.Ts}")
    if args.preset and not args.ctrl:
        raise CLIError("--preset needs --ctrl")
    if args.margins and not args.ctrl:
        raise CLIError("--margins needs --ctrl")
    if args.settings_file and not args.ctrl:
        raise CLIError("--settings needs --ctrl")
    p, sc, Ts = _analyze_rig(args)
    if args.plot:
        check_output(args.plot, "figure", what="pole map")
    if args.margins:
        mcls = _margins_class(args)
        cls = mcls if mcls.implements("poles") else None
    else:
        cls = _linear_class(args, "poles", "linear closed loop to analyse") if args.ctrl else None

    from uavrig.model.analysis import analyze, complex_pairs, plot_pole_map
    from uavrig.model.linearize import linearize

    lm = linearize(p, Ts=Ts, source=args.source)
    an = analyze(lm)
    groups: dict[str, np.ndarray] = {}
    label = ""
    latency = None if sc is None else _margins_latency(sc)
    if cls is not None:
        label, groups = _controller_poles(args, cls, p, lm, latency)
    report = _margins_report(args, mcls, p, sc, lm) if args.margins else None
    if args.json:
        out: dict[str, Any] = {
            "source": lm.source,
            "Ts": lm.Ts,
            "A_c": lm.A_c.tolist(), "B_c": lm.B_c.tolist(), "C_c": lm.C_c.tolist(),
            "A_d": lm.A_d.tolist(), "B_d": lm.B_d.tolist(),
            "eig_c": complex_pairs(an.eig_c), "eig_d": complex_pairs(an.eig_d),
            "schur": an.schur, "max_abs_eig_d": an.max_abs_eig_d,
            "reachability_rank": an.reachability_rank, "observability_rank": an.observability_rank,
            "u_e": lm.u_e.tolist(),
        }
        if groups:
            out["controller"] = label
            out["poles"] = {k: complex_pairs(v) for k, v in groups.items()}
        if report is not None:
            out["margins"] = report
    else:
        with np.printoptions(precision=4, suppress=True):
            print(f"Linearization about hover ({lm.source} model), u_e = [{lm.u_e[0]:.4f} N, 0], Ts = {lm.Ts} s")
            print("state x = [x, y, theta, phi, xd, yd, thetad, phid] (phi absolute), input u = [T, M]\n")
            for name in ("A_c", "B_c", "C_c", "A_d", "B_d"):
                print(_matrix_text(name, getattr(lm, name)) + "\n")
            print("continuous eigenvalues: " + ", ".join(f"{v:.4g}" for v in an.eig_c))
            print("discrete eigenvalues:   " + ", ".join(f"{v:.4g}" for v in an.eig_d))
            on_circle = int(np.sum(np.abs(np.abs(an.eig_d) - 1) < 1e-9))
            verdict = "is Schur (asymptotically stable)" if an.schur else "is NOT Schur"
            if not an.schur and on_circle:
                verdict += f": {on_circle} poles on the unit circle (x and y are free integrators: marginally stable)"
            print(f"|eig_d| max = {an.max_abs_eig_d:.6f} -> A_d {verdict}")
            print(f"reachability rank {an.reachability_rank}/{an.n}, observability rank {an.observability_rank}/{an.n}")
            for k, v in groups.items():
                print(f"{label} {k} poles: " + ", ".join(f"{z:.4g}" for z in v))
            if report is not None:
                print("\n" + _margins_text(report))
    if args.plot:
        title = f"Pole map: {label}" if label else f"Open-loop poles ({lm.source} model, Ts = {lm.Ts} s)"
        path = plot_pole_map(args.plot, an.eig_d, groups, title=title)
        print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print(json.dumps(out, indent=2))
    return EXIT_OK


def cmd_sim_free(args: argparse.Namespace) -> int:
    """``uavrig sim-free``: the free response of both models, plotted over each other."""
    import numpy as np

    p = params_from_args(args)
    _check_physics(args)
    if not args.duration > 0:
        raise CLIError(f"--duration must be positive, got {args.duration}")
    check_output(args.plot, "figure", what="figure")

    from uavrig.coords import STATE_NAMES, STATE_UNITS
    from uavrig.model.crosscheck import analytic_free_response, free_sample_period, mujoco_free_response

    x0 = np.zeros(8)
    x0[3] = args.phi0
    sample = free_sample_period(args.timestep)
    times, xs, plant = mujoco_free_response(p, x0, args.duration, sample, timestep=args.timestep,
                                            integrator=args.integrator)
    ref = analytic_free_response(p.replace(travel=1e3), x0, times)
    ev = plant.events
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
    for i, ax in enumerate(axes.T.ravel()):
        ax.plot(times, xs[:, i], label="MuJoCo plant")
        ax.plot(times, ref[:, i], "--", label="analytic model (no end stops)")
        ax.set_ylabel(f"{STATE_NAMES[i]} [{STATE_UNITS[i]}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Free response at hover thrust, phi0 = {args.phi0} rad")
    if ev.first_limit_time is not None:
        for ax in axes.ravel():
            ax.axvline(ev.first_limit_time, color="r", lw=0.8, alpha=0.6)
    fig.tight_layout()
    from uavrig.files import atomic_file

    out = Path(args.plot)
    with atomic_file(out) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    msg = f"wrote {out}"
    if ev.first_limit_time is not None:
        msg += (f"; the plant hit the travel limit of {sorted(ev.limit_joints)} at t = {ev.first_limit_time:.2f} s "
                "(red line), the analytic model has no end stops")
    if args.json:
        print(json.dumps({
            "final_state": dict(zip(STATE_NAMES, xs[-1].tolist(), strict=True)),
            "limit_hit": ev.first_limit_time is not None, "first_limit_time": ev.first_limit_time,
            "limit_joints": sorted(ev.limit_joints), "plot": str(out),
        }, indent=2))
        print(msg, file=sys.stderr)
    else:
        print(msg)
    return EXIT_OK


def cmd_export_controller(args: argparse.Namespace) -> int:
    """``uavrig export-controller FILE --ctrl NAME``."""
    p = params_from_args(args)
    if not args.Ts > 0:
        raise CLIError(f"--Ts must be positive, got {args.Ts}")
    out = check_output(args.file, "json", what="controller file")
    cls = _linear_class(args, "export", "fixed-gain law to export")

    from uavrig.files import atomic_write_text
    from uavrig.model.linearize import linearize

    ctrl = _linear_design(args, cls, p, linearize(p, Ts=args.Ts))
    try:
        data = {**ctrl.export(), "params": p.to_dict()}
    except ValueError as exc:  # a design the export cannot carry (e.g. one with latency)
        raise CLIError(str(exc)) from None
    try:
        atomic_write_text(out, json.dumps(data, indent=1))
    except OSError as exc:
        raise CLIError(f"cannot write {out} ({exc.strerror or exc})") from None
    print(f"wrote {out} ({data['controller']} / {data['preset']}, Ts = {data['Ts']} s)")
    return EXIT_OK


def cmd_export_model(args: argparse.Namespace) -> int:
    """``uavrig export-model FILE``."""
    p = params_from_args(args)
    out = check_output(args.file, "xml", what="model file")

    from uavrig.files import atomic_write_text
    from uavrig.model.plant import build_spec

    spec = build_spec(p, scene=not args.rig_only)
    spec.compile()
    try:
        atomic_write_text(out, spec.to_xml())
    except OSError as exc:
        raise CLIError(f"cannot write {out} ({exc.strerror or exc})") from None
    print(f"wrote {out}")
    return EXIT_OK
