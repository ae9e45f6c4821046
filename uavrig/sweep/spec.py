"""The sweep file: a base scenario, the controllers, the uncertain quantities, the sampling.

Read from YAML and checked like a scenario: every problem is one line naming the file and the key
path. The schema, with an example, is in ``docs/sweeps.md``; in short::

    name: robust-load
    scenario: scenario3            # a built-in scenario, a path (relative to this file), or a mapping
    set: {duration: 12}            # fixed changes to the base scenario (key path: value)
    controllers:
      - {controller: lqr, preset: design2}
      - {controller: nmpc, settings: {compile: false}, grid: {N: [20, 30]}}
    uncertain:                     # key path into the scenario: distribution
      params.m1: {dist: uniform, low: 0.1, high: 0.8}
      params.c_y: {dist: lognormal, median: 0.3, sigma: 0.4}
    sampling: {method: sobol, samples: 256, seed: 1}

A sample is the base scenario with every uncertain quantity set to its sampled value (and its own
seed): a fully resolved scenario, run through :func:`uavrig.sim.run` like any other.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from uavrig import validate as v
from uavrig.errors import InputError
from uavrig.resources import builtin_files, display_path, looks_like_path
from uavrig.sweep.paths import PathError, parse_path, set_path, with_values

DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "lognormal", "choice", "fixed", "grid")
METHODS: tuple[str, ...] = ("random", "sobol", "lhs")
SEED_MODES: tuple[str, ...] = ("per_sample", "base")
MAX_TASKS = 1_000_000
_BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"


class SweepError(InputError, ValueError):
    """A sweep file is malformed or cannot be resolved; the message names the key path of each problem."""


@dataclass(frozen=True)
class Quantity:
    """One uncertain quantity: a key path into the scenario and its distribution.

    Attributes:
        path: Key path (``params.m1``).
        dist: One of :data:`DISTRIBUTIONS`.
        args: The distribution's arguments as written (low/high, mean/std, median/sigma, values, value).

    """

    path: str
    dist: str
    args: Mapping[str, Any]

    @property
    def random(self) -> bool:
        """True when the quantity takes one unit-interval coordinate of the sampler."""
        return self.dist in ("uniform", "normal", "lognormal", "choice")

    @property
    def grid_values(self) -> tuple[Any, ...]:
        """The values of a grid quantity (empty for the others)."""
        if self.dist != "grid":
            return ()
        if "values" in self.args:
            return tuple(self.args["values"])
        import numpy as np

        # 12 significant digits: 0.3, not linspace's 0.30000000000000004 (a value as a user would write it)
        a = self.args
        return tuple(float(f"{x:.12g}") for x in np.linspace(a["low"], a["high"], int(a["num"])))

    def value(self, u: float) -> Any:
        """The quantity's value for the unit coordinate ``u`` in [0, 1) (random quantities)."""
        a = self.args
        if self.dist == "uniform":
            return float(a["low"] + u * (a["high"] - a["low"]))
        if self.dist == "choice":
            values = list(a["values"])
            return values[min(int(u * len(values)), len(values) - 1)]
        from scipy.stats import norm

        uu = min(max(u, 1e-12), 1.0 - 1e-12)  # a Sobol point may sit exactly on 0
        if self.dist == "normal":
            x = float(a["mean"] + a["std"] * norm.ppf(uu))
        else:  # lognormal: log(x) ~ N(log(median), sigma)
            import math

            x = float(a["median"] * math.exp(a["sigma"] * norm.ppf(uu)))
        if "clip" in a:
            x = min(max(x, a["clip"][0]), a["clip"][1])
        return x

    def nominal(self) -> Any:
        """A representative value (used to check the path before sampling)."""
        a = self.args
        if self.dist == "fixed":
            return a["value"]
        if self.dist == "grid":
            return self.grid_values[0]
        if self.dist == "choice":
            return a["values"][0]
        return self.value(0.5)


@dataclass(frozen=True)
class ControllerVariant:
    """One controller configuration of the sweep (a grid over settings gives several).

    Attributes:
        label: Unique name of the variant in the results (``lqr/design2``, ``nmpc/n30[N=20]``).
        controller: Registered name or ``file.py:Class``.
        preset: Preset (None: the scenario's choice, else the controller's default).
        settings: Settings over the preset's.
        grid_point: The grid's settings of this variant (empty without a grid).
        entry: The index of the ``controllers`` entry it came from (for messages).

    """

    label: str
    controller: str
    preset: str | None
    settings: Mapping[str, Any]
    grid_point: Mapping[str, Any] = field(default_factory=dict)
    entry: int = 0


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file. Build it with :func:`load_sweep` or :meth:`from_dict`.

    Attributes:
        name: Short name (the file's stem unless given).
        description: One line.
        base: The base scenario as a mapping (with ``set`` applied), as a scenario file would hold it.
        base_name: Where the base came from (a built-in name, a path, or "inline").
        controllers: The controller variants.
        quantities: The uncertain quantities, in file order.
        method: The sampler (:data:`METHODS`).
        samples: Number of draws of the random quantities (each draw is crossed with every grid point).
        seed: The sampler's seed.
        seeds: ``per_sample`` (each sample runs with its own seed, derived from the sweep's seed and the
            sample index) or ``base`` (every sample keeps the base scenario's seed).
        report: The report's options (``map``: two key paths for the success map).
        source: The file it came from.
        raw: The mapping as read.

    """

    name: str
    base: Mapping[str, Any]
    controllers: tuple[ControllerVariant, ...]
    quantities: tuple[Quantity, ...] = ()
    description: str = ""
    base_name: str = ""
    method: str = "random"
    samples: int = 1
    seed: int = 0
    seeds: str = "per_sample"
    report: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<sweep>"
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def grid(self) -> list[dict[str, Any]]:
        """Every point of the product of the grid quantities (one empty point when there are none)."""
        grids = [q for q in self.quantities if q.dist == "grid"]
        return [dict(zip([q.path for q in grids], combo, strict=True))
                for combo in itertools.product(*[q.grid_values for q in grids])]

    @property
    def n_samples(self) -> int:
        """Total number of samples: draws x grid points."""
        return self.samples * len(self.grid)

    def with_samples(self, n: int) -> Sweep:
        """The same sweep with ``n`` draws (``--samples``); refused (SweepError) beyond :data:`MAX_TASKS`
        runs, as the file's ``sampling.samples`` is.
        """
        import dataclasses

        out = dataclasses.replace(self, samples=int(n))
        _check_size(out, f"--samples {int(n)}")
        return out

    def with_params(self, params: Mapping[str, Any]) -> Sweep:
        """The same sweep on a base scenario whose ``params`` have these values (``--params``/``--param``);
        uncertain ``params.*`` quantities still set theirs over them. Checked like the file.
        """
        import copy
        import dataclasses

        base = copy.deepcopy(dict(self.base))
        base["params"] = {**dict(base.get("params") or {}), **dict(params)}
        new = dataclasses.replace(self, base=base)
        _check_against_scenario(new)
        return new

    def with_settings_file(self, settings_file: Any, name: str) -> Sweep:
        """The same sweep with every entry of the settings file's controller taking its preset and settings
        (``uavrig sweep --settings FILE``; a grid's points still go over them), labelled ``controller/name``.

        Raises:
            SweepError: no entry runs that controller, or two entries of it would get the same label.

        """
        import dataclasses

        ctrl = settings_file.controller
        out: list[ControllerVariant] = []
        for c in self.controllers:
            if c.controller != ctrl:
                out.append(c)
                continue
            tag = c.label[c.label.index("["):] if c.grid_point and "[" in c.label else ""
            out.append(dataclasses.replace(c, label=f"{ctrl}/{name}{tag}", preset=settings_file.preset,
                                           settings=_merge(dict(settings_file.settings), c.grid_point)))
        if all(c.controller != ctrl for c in self.controllers):
            raise SweepError(f"--settings: {settings_file.source} is for '{ctrl}', which no controller entry of "
                             f"{self.source} runs (its controllers: {', '.join(c.label for c in self.controllers)})")
        labels = [c.label for c in out]
        if len(set(labels)) != len(labels):
            raise SweepError(f"--settings: {self.source} has several '{ctrl}' entries, which would all be "
                             f"{ctrl}/{name}: give the file to one entry instead (controllers[i].settings: FILE)")
        return dataclasses.replace(self, controllers=tuple(out))

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "<sweep>", name: str = "sweep", folder: Path | None = None) -> Sweep:
        """Build and check a sweep from a mapping; ``folder`` resolves a relative scenario path."""
        return _parse(data, source, default_name=name, folder=folder or Path.cwd())


# --- loading ------------------------------------------------------------------------------------------


def builtin_sweeps() -> dict[str, Path]:
    """Built-in sweep files by name."""
    return builtin_files(_BUILTIN_DIR)


def load_sweep(spec: str | Path) -> Sweep:
    """A sweep from a built-in name (``robust-load``) or a YAML path.

    Raises:
        SweepError: unknown name, unreadable file or bad values (each line names the key path).

    """
    data, source, path = v.read_named_yaml(spec, builtin_sweeps, what="sweep", error=SweepError)
    return _parse(data, source, default_name=path.stem, folder=path.parent)


# --- checking ---------------------------------------------------------------------------------------------

_TOP = ("name", "description", "scenario", "set", "controllers", "uncertain", "sampling", "report")
_POS = v.Number(lo=0.0, lo_open=True)
_DIST_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # dist: (required, optional)
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("clip",)),
    "lognormal": (("median", "sigma"), ("clip",)),
    "choice": (("values",), ()),
    "fixed": (("value",), ()),
    "grid": ((), ("values", "low", "high", "num")),
}


def _parse(data: Any, source: str, *, default_name: str, folder: Path) -> Sweep:
    c = v.Checker(source)
    if data is None:
        raise SweepError(f"{source}: the file is empty (expected a mapping with scenario, controllers, uncertain)")
    top = c.mapping(data, "", required=("scenario", "controllers"), optional=[k for k in _TOP if k not in (
        "scenario", "controllers")])
    name = c.get(top, "name", "", v.String(nonempty=True), default=default_name) or default_name
    description = c.get(top, "description", "", v.String(), default="") or ""

    base, base_name = _parse_base(c, top.get("scenario"), folder) if "scenario" in top else ({}, "")
    if "set" in top:
        changes = top["set"]
        if not isinstance(changes, Mapping):
            c.fail("set", f"expected a mapping of key path (duration, params.m3) to value, got {v.describe(changes)}")
        elif base:
            for path, value in changes.items():
                try:
                    set_path(base, str(path), value)
                except PathError as exc:
                    c.fail(f"set.{path}", str(exc))

    controllers = _parse_controllers(c, top["controllers"], folder) if "controllers" in top else ()
    quantities = _parse_uncertain(c, top["uncertain"]) if "uncertain" in top else ()

    method, samples, seed, seeds = "random", None, 0, "per_sample"
    if "sampling" in top:
        s = c.mapping(top["sampling"], "sampling", optional=("method", "samples", "seed", "seeds"))
        method = c.get(s, "method", "sampling", v.Choice(METHODS), default="random")
        samples = c.get(s, "samples", "sampling", v.Integer(lo=1, hi=MAX_TASKS), default=None)
        seed = c.get(s, "seed", "sampling", v.Integer(lo=0), default=0)
        seeds = c.get(s, "seeds", "sampling", v.Choice(SEED_MODES), default="per_sample")
    if samples is None:
        samples = 1 if not any(q.random for q in quantities) else None
        if samples is None and not c.errors:
            c.fail("sampling.samples", "missing: the number of draws of the random quantities")

    report: dict[str, Any] = {}
    if "report" in top:
        r = c.mapping(top["report"], "report", optional=("map",))
        if "map" in r:
            m = c.check(r["map"], "report.map", v.ListOf(v.String(nonempty=True), length=2, what="key paths"))
            if m is not None:
                paths = [q.path for q in quantities]
                for i, p in enumerate(m):
                    if p not in paths:
                        c.fail(f"report.map[{i}]", f"expected one of the uncertain quantities ({', '.join(paths)}), "
                                                   f"got {p!r}")
                report["map"] = list(m)
    c.raise_if_any(SweepError)
    sweep = Sweep(name=name, description=description, base=base, base_name=base_name, controllers=controllers,
                  quantities=quantities, method=method, samples=int(samples or 1), seed=seed, seeds=seeds,
                  report=report, source=source, raw=dict(data))
    _check_size(sweep, f"{source}: sampling.samples")
    _check_against_scenario(sweep)
    return sweep


def _check_size(sweep: Sweep, where: str) -> None:
    """Refuse a sweep of more than :data:`MAX_TASKS` runs (samples x controllers) before any is planned."""
    if sweep.n_samples * max(len(sweep.controllers), 1) > MAX_TASKS:
        raise SweepError(f"{where}: {sweep.n_samples} samples x {len(sweep.controllers)} controllers "
                         f"is more than {MAX_TASKS} runs")


def _parse_base(c: v.Checker, value: Any, folder: Path) -> tuple[dict[str, Any], str]:
    """The base scenario as a mapping (a name or path is read; a mapping is taken as is)."""
    from uavrig.scenario.schema import builtin_scenarios

    if isinstance(value, Mapping):
        return json.loads(json.dumps(dict(value))), "inline"
    if not isinstance(value, str) or not value:
        c.fail("scenario", f"expected a built-in scenario name, a path to a scenario file or a scenario mapping, "
                           f"got {v.describe(value)}")
        return {}, ""
    if looks_like_path(value):
        p = Path(value).expanduser()
        path = p if p.is_absolute() else folder / p
    else:
        builtins = builtin_scenarios()
        if value not in builtins:
            c.fail("scenario", f"unknown scenario '{value}' (built-in: {', '.join(builtins)}; or a path to a file)")
            return {}, ""
        path = builtins[value]
    try:
        data = v.load_yaml(path.read_text())
    except OSError as exc:
        c.fail("scenario", f"cannot read the scenario file {display_path(path)} ({exc.strerror})")
        return {}, ""
    except yaml.YAMLError as exc:
        c.fail("scenario", f"{display_path(path)}: not valid YAML ({v.yaml_problem(exc)})")
        return {}, ""
    if not isinstance(data, Mapping):
        c.fail("scenario", f"{display_path(path)}: expected a scenario mapping, got {v.describe(data)}")
        return {}, ""
    data = dict(data)
    data.setdefault("name", path.stem)
    return data, value


def _parse_controllers(c: v.Checker, value: Any, folder: Path) -> tuple[ControllerVariant, ...]:
    seq = c.sequence(value, "controllers", "{controller, preset, settings, grid} entries")
    if seq is None:
        return ()
    if not seq:
        c.fail("controllers", "expected at least one controller, got an empty list")
    out: list[ControllerVariant] = []
    for i, item in enumerate(seq):
        p = f"controllers[{i}]"
        if isinstance(item, str):
            item = {"controller": item}
        e = c.mapping(item, p, required=("controller",), optional=("preset", "settings", "grid", "label"))
        if not isinstance(item, Mapping) or "controller" not in e:
            continue
        ctrl = c.get(e, "controller", p, v.String(nonempty=True))
        preset = c.get(e, "preset", p, v.Nullable(v.String(nonempty=True)), default=None)
        settings = e.get("settings", {})
        from_file = ""
        if isinstance(settings, str) and ctrl is not None:  # a settings file (uavrig tune's best.yaml)
            loaded = _settings_file(c, settings, ctrl, folder, f"{p}.settings")
            settings = dict(loaded.settings) if loaded is not None else {}
            if loaded is not None:
                preset = preset or loaded.preset
                from_file = Path(str(e["settings"])).stem
        if not isinstance(settings, Mapping):
            c.fail(f"{p}.settings", f"expected a mapping of setting name to value, got {v.describe(settings)}")
            settings = {}
        label = c.get(e, "label", p, v.String(nonempty=True), default=None)
        grid: dict[str, tuple[Any, ...]] = {}
        if "grid" in e:
            g = e["grid"]
            if not isinstance(g, Mapping) or not g:
                c.fail(f"{p}.grid", f"expected a mapping of setting name to a list of values, got {v.describe(g)}")
            else:
                for key, vals in g.items():
                    vs = c.check(vals, f"{p}.grid.{key}", v.ListOf(min_length=1, what="setting values"))
                    if vs is not None:
                        grid[str(key)] = vs
        if ctrl is None:
            continue
        base_label = label or (f"{ctrl}/{from_file}" if from_file else f"{ctrl}/{preset}" if preset else ctrl)
        combos = [dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())] or [{}]
        for point in combos:
            tag = ",".join(f"{k}={_short(val)}" for k, val in point.items())
            out.append(ControllerVariant(label=f"{base_label}[{tag}]" if tag else base_label, controller=ctrl,
                                         preset=preset, settings=_merge(dict(settings), point), grid_point=point,
                                         entry=i))
    labels = [o.label for o in out]
    for lab in sorted({x for x in labels if labels.count(x) > 1}):
        c.fail("controllers", f"two entries have the label '{lab}': give them different presets, or a 'label'")
    return tuple(out)


def _settings_file(c: v.Checker, text: str, ctrl: str, folder: Path, path: str) -> Any:
    """A controller entry's ``settings: FILE`` (relative to the sweep file), or None after recording why not."""
    from uavrig.registry import SettingsFileError, load_settings_file

    p = Path(text).expanduser()
    try:
        return load_settings_file(p if p.is_absolute() else folder / p, controller=ctrl)
    except SettingsFileError as exc:
        c.fail(path, str(exc))
        return None


def _merge(settings: dict[str, Any], point: Mapping[str, Any]) -> dict[str, Any]:
    from uavrig.registry import merge_settings

    return dict(merge_settings(settings, point))


def _short(value: Any) -> str:
    return json.dumps(value, separators=(",", ":")) if not isinstance(value, str) else value


def _parse_uncertain(c: v.Checker, value: Any) -> tuple[Quantity, ...]:
    if not isinstance(value, Mapping):
        c.fail("uncertain", f"expected a mapping of key path (params.m1) to a distribution, got {v.describe(value)}")
        return ()
    out: list[Quantity] = []
    for path, spec in value.items():
        p = f"uncertain.{path}"
        try:
            parse_path(str(path))
        except PathError as exc:
            c.fail(p, str(exc))
            continue
        if str(path) == "seed" or str(path).startswith("controllers"):
            c.fail(p, "not an uncertain quantity (the run's seed follows sampling.seeds; controller settings "
                      "are swept with controllers[i].grid)")
            continue
        e = c.mapping(spec, p, required=("dist",), optional=("low", "high", "mean", "std", "median", "sigma",
                                                            "values", "value", "clip", "num"))
        if not isinstance(spec, Mapping) or "dist" not in e:
            continue
        dist = c.get(e, "dist", p, v.Choice(DISTRIBUTIONS))
        if dist is None:
            continue
        required, optional = _DIST_KEYS[dist]
        n_err = len(c.errors)
        for key in e:
            if key != "dist" and key not in (*required, *optional):
                c.fail(f"{p}.{key}", f"not an argument of a {dist} distribution (it takes: "
                                     f"{', '.join((*required, *optional)) or 'values, or low/high/num'})")
        for key in required:
            if key not in e:
                c.fail(f"{p}.{key}", f"missing: a {dist} distribution needs {', '.join(required)}")
        args: dict[str, Any] = {}
        for key in ("low", "high", "mean", "median"):
            if key in e:
                args[key] = c.get(e, key, p, v.Number())
        for key in ("std", "sigma"):
            if key in e:
                args[key] = c.get(e, key, p, _POS)
        if "num" in e:
            args["num"] = c.get(e, "num", p, v.Integer(lo=1, hi=100_000))
        if "values" in e:
            args["values"] = c.check(e["values"], f"{p}.values", v.ListOf(min_length=1, what="values"))
        if "value" in e:
            args["value"] = e["value"]
        if "clip" in e:
            args["clip"] = c.check(e["clip"], f"{p}.clip", v.ListOf(v.Number(), length=2, what="numbers [lo, hi]"))
        if len(c.errors) > n_err or any(a is None for a in args.values()):
            continue
        if dist == "uniform" and not args["low"] < args["high"]:
            c.fail(f"{p}.high", f"expected a number > low ({args['low']:g}), got {args['high']:g}")
            continue
        if dist == "lognormal" and not args["median"] > 0:
            c.fail(f"{p}.median", f"expected a number > 0 (a lognormal quantity is positive), got {args['median']:g}")
            continue
        if "clip" in args and not args["clip"][0] < args["clip"][1]:
            c.fail(f"{p}.clip", f"expected [lo, hi] with lo < hi, got {list(args['clip'])}")
            continue
        if dist == "grid":
            if ("values" in args) == any(k in args for k in ("low", "high", "num")) or (
                    "values" not in args and not all(k in args for k in ("low", "high", "num"))):
                c.fail(p, "a grid takes either values: [...] or low, high and num (evenly spaced, ends included)")
                continue
        out.append(Quantity(str(path), dist, args))
    return tuple(out)


def _check_against_scenario(sweep: Sweep) -> None:
    """The base scenario with every quantity at a representative value must be a valid scenario.

    A key path that the scenario does not know is reported with the scenario's own message (which
    names the key path), prefixed by the sweep file and ``uncertain.<path>`` where it applies.
    """
    from uavrig.scenario.schema import Scenario, ScenarioError

    values = {q.path: q.nominal() for q in sweep.quantities}
    problems: list[str] = []
    base = dict(sweep.base)
    for q in sweep.quantities:
        try:
            base = with_values(base, {q.path: values[q.path]})
        except PathError as exc:
            problems.append(f"{sweep.source}: uncertain.{q.path}: {exc}")
    if problems:
        raise SweepError("\n".join(problems))
    try:
        Scenario.from_dict(base, source=f"{sweep.source}: the scenario", name=str(base.get("name", "sample")))
    except ScenarioError as exc:
        raise SweepError(str(exc)) from exc


def quantity_names(sweep: Sweep) -> list[str]:
    """The key paths of the quantities whose value varies between samples (not ``fixed``)."""
    return [q.path for q in sweep.quantities if q.dist != "fixed"]


def describe_sweep(sweep: Sweep) -> dict[str, Any]:
    """A JSON-able summary of the sweep (what the report and the manifest show)."""
    return {
        "name": sweep.name,
        "description": sweep.description,
        "source": sweep.source,
        "scenario": sweep.base_name,
        "controllers": [c.label for c in sweep.controllers],
        "quantities": {q.path: {"dist": q.dist, **{k: (list(a) if isinstance(a, Sequence) and not isinstance(a, str)
                                                      else a) for k, a in q.args.items()}}
                       for q in sweep.quantities},
        "method": sweep.method,
        "samples": sweep.n_samples,
        "draws": sweep.samples,
        "seed": sweep.seed,
        "seeds": sweep.seeds,
    }


__all__ = ["Sweep", "SweepError", "Quantity", "ControllerVariant", "load_sweep", "builtin_sweeps",
           "quantity_names", "describe_sweep", "DISTRIBUTIONS", "METHODS"]
