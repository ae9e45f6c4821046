"""``uavrig experiment`` (the virtual lab: a built-in identification experiment on the MuJoCo plant)
and ``uavrig identify`` (output-error fitting of the rig's parameters to measured data).

Exit codes: 0 done, 2 for a usage error or bad data (one line naming the file, line and column).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from uavrig.cli.common import CLIError, add_rig_options, check_output, out_path_arg, parse_assignments, rig_params
from uavrig.errors import EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``experiment`` and ``identify`` subcommands."""
    e = sub.add_parser(
        "experiment", help="run a built-in identification experiment in the virtual lab (writes CSV + YAML)",
        description="Run a built-in identification experiment on the MuJoCo plant with joints locked and the "
                    "rig's sensor model (noise, encoder quantization); write the data CSV and, beside it, its "
                    "experiment YAML. Experiments: pendulum-decay, quad-decay, drag-x, drag-y, excitation, "
                    "thrust-stand.",
    )
    e.add_argument("name", metavar="NAME", nargs="?", help="experiment name (see --list)")
    e.add_argument("--set", action="append", default=[], metavar="P=V", dest="settings",
                   help="an experiment setting (duration, dt, phi0, ...; noise_x.., quantization) or a rig "
                        "parameter (c_phi=0.03, l=0.735, ...); repeatable")
    add_rig_options(e)
    e.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    e.add_argument("--out", type=out_path_arg, metavar="DATA.csv",
                   help="the data file to write (its YAML goes beside it)")
    e.add_argument("--list", action="store_true", help="list the experiments and their settings")
    e.add_argument("--json", action="store_true", help="with --list: as JSON")
    e.set_defaults(func=cmd_experiment)

    i = sub.add_parser(
        "identify", help="fit rig parameters to measured data (output error, with intervals)",
        description="Fit physical parameters of the rig to one or several experiments by simulation error "
                    "through the analytic model with the experiments' joints locked; report estimates, "
                    "standard errors, 95 % intervals, correlations, fit % per output.",
    )
    i.add_argument("files", nargs="+", metavar="EXP.yaml|DATA.csv",
                   help="experiment files (YAML) or data files (CSV; --locked says which joints were fixed)")
    i.add_argument("--fit", required=True, metavar="P1,P2,...", help="parameters to fit (names as in params)")
    i.add_argument("--locked", metavar="J1,J2|J=V,...",
                   help="joints fixed in the CSV experiments (x, y, theta, phi), at 0 or at the value given "
                        "(default: what the CSV's '# locked:' line says, as `uavrig experiment` writes it)")
    i.add_argument("--offsets", metavar="O1,O2", help="outputs with an unknown constant offset to fit as well")
    i.add_argument("--thrust-map", metavar="eq18|TABLE.csv", default="eq18",
                   help="map for ESC command columns cmd_l/cmd_r: the thesis's eq. 18 (default) or a thrust-stand "
                        "table (columns command, thrust_N/thrust_kgf/thrust_g)")
    add_rig_options(i)  # --params base.yaml (starting values and the fixed parameters), --param K=V
    i.add_argument("--out", type=out_path_arg, metavar="fitted.yaml",
                   help="write the fitted parameters (a --params file)")
    i.add_argument("--plot", type=Path, metavar="fig.png", help="figure of measured vs simulated outputs")
    i.add_argument("--json", action="store_true", help="print the result as one JSON object")
    i.add_argument("--max-step", type=float, default=0.005, metavar="S",
                   help="largest RK4 step of the fitting model [s] (default 0.005)")
    i.set_defaults(func=cmd_identify)


def cmd_experiment(args: argparse.Namespace) -> int:
    """Run ``uavrig experiment``."""
    from uavrig.identify import lab

    if args.list:
        rows: dict[str, dict[str, Any]] = {
            n: {"description": e.description, "settings": dict(e.settings), "identifies": list(e.fit_hint),
                "locked": sorted(e.locked(e.settings))} for n, e in lab.EXPERIMENTS.items()}
        rows["excitation"] = {"description": lab.EXCITATION_DESCRIPTION, "settings": lab.EXCITATION_SETTINGS,
                              "identifies": ["c_x", "c_y", "c_theta", "c_phi", "I_S1", "I_S2"], "locked": []}
        rows["thrust-stand"] = {"description": lab.THRUST_STAND_DESCRIPTION, "settings": lab.THRUST_STAND_SETTINGS,
                                "identifies": list(lab.THRUST_COEFFICIENTS), "locked": []}
        for r in rows.values():
            r["units"] = {k: lab.SETTING_UNITS.get(k, "") for k in r["settings"]}
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            for n, r in rows.items():
                sets = ", ".join(f"{k}={v:g}" + (f" {r['units'][k]}" if r["units"][k] else "")
                                 for k, v in r["settings"].items())
                print(f"{n:16s} {r['description']}\n{'':16s} settings: {sets}")
            print("units: SI and radians, but drag-x's tilt in degrees; cmd_* on the ESC's 0..180 servo scale")
        return EXIT_OK
    if not args.name:
        raise CLIError("experiment: name an experiment (uavrig experiment --list shows them)")
    if args.out is None:
        raise CLIError("experiment: --out DATA.csv is required")
    if args.out.suffix.lower() != ".csv":
        raise CLIError(f"--out {args.out}: expected a .csv file name (the experiment YAML is written beside it)")
    check_output(args.out, "file", "data file")
    values = parse_assignments(args.settings)
    base = rig_params(args)
    if args.name == "thrust-stand":
        run, doc = lab.run_thrust_stand(values, seed=args.seed)
    elif args.name == "excitation":
        run, doc = lab.run_excitation(values, seed=args.seed, base=base)
    else:
        lab.split_settings(args.name, values, base)  # everything checked before the run
        run, doc = lab.run_experiment(args.name, values, seed=args.seed, base=base)
    csv_path, yml = lab.write_run(args.out, run, doc)
    print(f"wrote {csv_path} ({len(run.t)} samples) and {yml}", file=sys.stderr)
    return EXIT_OK


def _split_list(text: str | None) -> list[str]:
    return [s.strip() for s in (text or "").split(",") if s.strip()]


def cmd_identify(args: argparse.Namespace) -> int:
    """Run ``uavrig identify``."""
    from uavrig.identify.data import load_experiment, parse_locked, read_csv

    for path, kind, what in ((args.out, "file", "parameter file"), (args.plot, "figure", "figure")):
        if path is not None:
            check_output(path, kind, what)
    base = rig_params(args)
    names = _split_list(args.fit)
    tmap = _thrust_map(args.thrust_map)
    locked = parse_locked(args.locked, "--locked") if args.locked is not None else None
    loaded = []  # (dataset, locked joints from the command line or None); read before the heavy imports
    for f in args.files:
        path = Path(f)
        if path.suffix.lower() in (".yaml", ".yml"):
            if locked is not None:
                raise CLIError(f"--locked applies to CSV files; {f} says its own locked joints")
            loaded += [(d, None) for d in load_experiment(path)]
        elif path.suffix.lower() == ".csv":
            ds = read_csv(path)
            loaded.append((ds, locked if locked is not None else _csv_locked(ds, path)))
        else:
            raise CLIError(f"{f}: expected an experiment file (.yaml) or a data file (.csv)")
    if not 0 < args.max_step <= 0.1:
        raise CLIError(f"--max-step: expected 0 < S <= 0.1 s, got {args.max_step}")
    from uavrig.identify import fit as fitmod  # CasADi, SciPy

    datasets = [fitmod.apply_locked(d, lk) for d, lk in loaded]
    result = fitmod.fit(datasets, names, base, offsets=_split_list(args.offsets), thrust_map=tmap,
                        max_step=args.max_step)
    quick = closed_form_checks(datasets, base)
    if args.out is not None:
        fitmod.write_params_yaml(args.out, result, sources=[str(f) for f in args.files])
    if args.plot is not None:
        from uavrig.identify.plots import plot_fit

        plot_fit(args.plot, datasets, result)
    if args.json:
        print(json.dumps({**result.to_json(), "closed_form": quick}, indent=2))
    else:
        print(report_text(result))
        for q in quick:
            print(f"closed form ({q['source']}): decay {q['sigma']:.4g} 1/s, {q['omega']:.4g} rad/s -> c_phi = "
                  f"{q['c_phi']:.4g} +- {q['c_phi_std']:.2g} N m s, I_S1 from the frequency {q['I_S1_from_omega']:.4g}")
    for w in result.warnings:
        print(f"uavrig: warning: {w}", file=sys.stderr)
    return EXIT_OK


def closed_form_checks(datasets: Any, base: Any) -> list[dict[str, Any]]:
    """The thesis's quick method beside the fit: a damped-cosine fit of every record in which only phi
    moves (x, y, theta locked), read as the compound pendulum of ``base`` (see docs/identify.md).
    """
    from uavrig.identify import closed_forms

    out = []
    for d in datasets:
        if set(d.locked) != {"x", "y", "theta"} or "phi" not in d.columns:
            continue
        try:
            fitd = closed_forms.decay_fit(d.t, d.columns["phi"])
        except ValueError:
            continue
        r = closed_forms.pendulum_from_decay(fitd.sigma, fitd.omega, base)
        out.append({"source": d.source, "sigma": fitd.sigma.value, "omega": fitd.omega.value,
                    "c_phi": r.c_phi.value, "c_phi_std": r.c_phi.std, "I_S1_from_omega": r.I_S1_from_omega.value,
                    "fit_percent": fitd.fit_percent})
    return out


def _thrust_map(spec: str) -> Any:
    from uavrig.realism.actuators import TableThrustMap, ThrustMapError, eq18

    if spec == "eq18":
        return eq18()
    try:
        return TableThrustMap.from_csv(spec)
    except ThrustMapError as exc:
        raise CLIError(f"--thrust-map: {exc}") from exc


def _csv_locked(ds: Any, path: Path) -> dict[str, float]:
    """The locked joints of a CSV given without ``--locked``: those its ``# locked:`` line states. A CSV
    that names a ``uavrig experiment`` but not its locked joints is refused at once (fitted with every
    joint free it runs for minutes, to a fit that misses the truth).
    """
    if "locked" in ds.meta:
        return dict(ds.meta["locked"])
    name = ds.meta.get("experiment")
    if name:
        yml = path.with_suffix(".yaml")
        alt = f", or fit its experiment file {yml}, which says them" if yml.is_file() else ""
        raise CLIError(f"{path}: recorded by `uavrig experiment {name}`, but the file does not say which joints "
                       f"were locked: give --locked (e.g. --locked x,y,theta){alt}")
    return {}


def report_text(result: Any) -> str:
    """A short table of the estimates and the fit per output."""
    lines = [f"{'parameter':10s} {'estimate':>12s} {'std':>10s}  95 % interval"]
    for n, v in result.estimates.items():
        s, ci = result.std[n], result.ci95[n]
        lines.append(f"{n:10s} {v:12.6g} {s:10.3g}  [{ci[0]:.6g}, {ci[1]:.6g}]" if s is not None and ci
                     else f"{n:10s} {v:12.6g} {'-':>10s}  not determined by the data")
    lines.append("fit (NRMSE): " + ", ".join(f"{k} {v:.1f} %" for k, v in result.fit_percent.items()))
    # no cost: the residuals are weighted by their own fitted noise, so it is N/2 for a good fit and a bad one
    lines.append(f"converged: {'yes' if result.converged else 'no'}")
    return "\n".join(lines)
