"""The tune file: a sweep to evaluate on, a controller, a search space, objectives, constraints, a held-out check.

Read from YAML and checked like a sweep file: every problem is one line naming the file and the key
path. The schema, with an example, is in ``docs/tune.md``; in short::

    name: lqr-lab
    sweep: lab-tune                  # a built-in sweep, a path (relative to this file), or a sweep mapping
    samples: 16                      # draws of the sweep per trial (default: the sweep's own count)
    controller: {controller: lqr, preset: design2}
    space:                           # setting key path -> range or choices
      Q[0]: {low: 1, high: 1000, log: true}
      R[0]: {low: 1.0e-4, high: 0.1, log: true}
      noise_input: {choices: [all, velocities]}
      poles: {shape: pairs, wn: {low: 2, high: 12, log: true}, zeta: {low: 0.5, high: 1}, spread: {low: 1, high: 2}}
    objective: {cvar90(settling_time): 1.0, cvar90(max_abs_phi): 2.0}   # weighted sum, minimized
    constraints: ["success_rate >= 0.95"]
    heldout: {seed: 101, samples: 32, baselines: [{controller: lqr, preset: design2}]}

A trial's settings are the controller entry's settings with every searched value set at its key path
(:func:`uavrig.sweep.paths.set_path`): ``Q[0]`` is entry 0 of the preset's ``Q``; ``latency.command_delay``
a key of the ``latency`` group. A setting is known when the controller declares it (its settings class,
or, without one, one of its presets), so a setting a controller gains later is tunable without a change here.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig import validate as v
from uavrig.errors import InputError
from uavrig.resources import builtin_files, looks_like_path
from uavrig.sweep.paths import PathError, parse_path, set_path
from uavrig.sweep.report import METRICS

_BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
#: Statistics a term or constraint may take of a summary metric (over the runs of one trial).
STATISTICS: tuple[str, ...] = ("mean", "median", "p95", "cvar90", "max")
#: Rates a term or constraint may name (fractions of the runs, from the sweep report).
RATES: tuple[str, ...] = ("success_rate", "completed_rate", "settled_rate", "no_travel_violation_rate")
#: Terms that are minimized as written: 1 - the matching rate.
FAILURE_TERMS: dict[str, str] = {"failure_rate": "success_rate"}
SAMPLERS: tuple[str, ...] = ("tpe", "nsga2", "random")
SHAPES: tuple[str, ...] = ("pairs",)
_SHAPE_ARGS: dict[str, tuple[str, ...]] = {"pairs": ("wn", "zeta", "spread")}
_TERM = re.compile(r"^\s*([a-z0-9_]+)\s*\(\s*([a-zA-Z0-9_]+)\s*\)\s*$")
_CONSTRAINT = re.compile(r"^\s*(.+?)\s*(>=|<=)\s*([-+0-9.eE]+)\s*$")
_TOP = ("name", "description", "sweep", "samples", "controller", "space", "objective", "constraints",
        "sampler", "pruning", "trials", "heldout")


#: The most trials a study may ask for (a tune file's ``trials``, ``uavrig tune --trials``).
MAX_TRIALS = 100_000


class TuneError(InputError, ValueError):
    """A tune file is malformed or cannot be resolved; the message names the key path of each problem."""


@dataclass(frozen=True)
class Param:
    """One searched setting: a range (``low``/``high``, ``log``, ``step`` for a whole number) or ``choices``.

    Attributes:
        name: The Optuna parameter's name (the key path; ``poles.wn`` for a shape's parameter).
        kind: ``float``, ``int`` or ``choice``.
        low, high: The range (``float``/``int``).
        log: Sampled on a log scale.
        step: The step of an ``int`` range (default 1).
        choices: The values of a ``choice``.

    """

    name: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    step: int = 1
    choices: tuple[Any, ...] = ()

    def nominal(self) -> Any:
        """A value inside the range (its middle, geometric on a log scale) or the first choice."""
        if self.kind == "choice":
            return self.choices[0]
        mid = math.sqrt(self.low * self.high) if self.log else 0.5 * (self.low + self.high)
        if self.kind == "int":
            return int(self.low + self.step * round((mid - self.low) / self.step))
        return float(mid)


@dataclass(frozen=True)
class Setting:
    """One entry of ``space``: a setting path searched directly, or a shape made of a few parameters.

    Attributes:
        path: The setting's key path (``Q[0]``, ``latency.command_delay``, ``poles``).
        params: Its Optuna parameters (one, or a shape's).
        shape: The shape's name ("" for a direct setting).

    """

    path: str
    params: tuple[Param, ...]
    shape: str = ""


@dataclass(frozen=True)
class Term:
    """``weight * stat(metric)`` or ``weight * rate``: one term of an objective (each minimized)."""

    text: str
    weight: float
    metric: str
    stat: str = ""


@dataclass(frozen=True)
class Constraint:
    """``name >= bound`` or ``name <= bound`` on a rate or ``stat(metric)`` of a trial's rows."""

    text: str
    metric: str
    stat: str
    op: str
    bound: float


@dataclass(frozen=True)
class Baseline:
    """A design run beside the winner on the held-out samples (``controller``, ``preset``, ``settings``)."""

    controller: str
    preset: str | None
    settings: Mapping[str, Any]
    label: str


@dataclass(frozen=True)
class Tune:
    """A checked tune file (see the module docstring). Build it with :func:`load_tune` or :meth:`from_dict`."""

    name: str
    sweep: Any  # uavrig.sweep.Sweep: the tuning samples (controllers replaced per trial)
    controller: str
    preset: str | None
    settings: Mapping[str, Any]
    space: tuple[Setting, ...]
    objectives: tuple[tuple[Term, ...], ...]
    constraints: tuple[Constraint, ...] = ()
    sampler: str = "tpe"
    seed: int = 0
    startup_trials: int = 10
    population: int = 20
    pruning: bool = True
    trials: int = 40
    heldout_seed: int | None = None
    heldout_samples: int | None = None
    baselines: tuple[Baseline, ...] = ()
    description: str = ""
    source: str = "<tune>"
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def params(self) -> tuple[Param, ...]:
        """Every Optuna parameter, in file order."""
        return tuple(p for s in self.space for p in s.params)

    @property
    def multi(self) -> bool:
        """True with several objectives (a Pareto front)."""
        return len(self.objectives) > 1

    def heldout_sweep(self) -> Any:
        """The held-out samples: the sweep with the held-out seed and count (None without a held-out check)."""
        if self.heldout_seed is None:
            return None
        sw = dataclasses.replace(self.sweep, seed=int(self.heldout_seed), name=f"{self.name}-heldout")
        return sw.with_samples(int(self.heldout_samples or self.sweep.samples))

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "<tune>", name: str = "tune", folder: Path | None = None) -> Tune:
        """Build and check a tune from a mapping; ``folder`` resolves relative paths."""
        return _parse(data, source, default_name=name, folder=folder or Path.cwd())


# --- loading ------------------------------------------------------------------------------------------------


def builtin_tunes() -> dict[str, Path]:
    """Built-in tune files by name."""
    return builtin_files(_BUILTIN_DIR)


def load_tune(spec: str | Path) -> Tune:
    """A tune from a built-in name (``lqr-lab``) or a YAML path.

    Raises:
        TuneError: unknown name, unreadable file or bad values (each line names the key path).

    """
    data, source, path = v.read_named_yaml(spec, builtin_tunes, what="tune", error=TuneError)
    return _parse(data, source, default_name=path.stem, folder=path.parent)


# --- checking -----------------------------------------------------------------------------------------------


def _parse(data: Any, source: str, *, default_name: str, folder: Path) -> Tune:
    c = v.Checker(source)
    if data is None:
        raise TuneError(f"{source}: the file is empty (expected a mapping with sweep, controller, space, objective)")
    top = c.mapping(data, "", required=("sweep", "controller", "space", "objective"),
                    optional=[k for k in _TOP if k not in ("sweep", "controller", "space", "objective")])
    c.raise_if_any(TuneError)
    name = c.get(top, "name", "", v.String(nonempty=True), default=default_name) or default_name
    description = c.get(top, "description", "", v.String(), default="") or ""
    samples = c.get(top, "samples", "", v.Integer(lo=1, hi=100_000), default=None)
    trials = c.get(top, "trials", "", v.Integer(lo=1, hi=MAX_TRIALS), default=40)

    ctrl, preset, settings, cls = _parse_controller(c, top["controller"], "controller", folder)
    space = _parse_space(c, top["space"], cls, settings, preset) if cls is not None else ()
    objectives = _parse_objectives(c, top["objective"])
    constraints = _parse_constraints(c, top.get("constraints", []))
    sampler, seed, startup, population = "tpe", 0, 10, 20
    if "sampler" in top:
        s = c.mapping(top["sampler"], "sampler", optional=("kind", "seed", "startup_trials", "population"))
        sampler = c.get(s, "kind", "sampler", v.Choice(SAMPLERS), default=None)
        seed = c.get(s, "seed", "sampler", v.Integer(lo=0), default=0)
        startup = c.get(s, "startup_trials", "sampler", v.Integer(lo=0), default=10)
        population = c.get(s, "population", "sampler", v.Integer(lo=2), default=20)
    if sampler is None:
        sampler = "nsga2" if len(objectives) > 1 else "tpe"
    pruning = c.get(top, "pruning", "", v.Boolean(), default=True)

    heldout_seed = heldout_samples = None
    baselines: list[Baseline] = []
    if "heldout" in top:
        h = c.mapping(top["heldout"], "heldout", required=("seed",), optional=("samples", "baselines"))
        heldout_seed = c.get(h, "seed", "heldout", v.Integer(lo=0), default=None)
        heldout_samples = c.get(h, "samples", "heldout", v.Integer(lo=1, hi=100_000), default=None)
        for i, item in enumerate(c.sequence(h.get("baselines", []), "heldout.baselines", "controller entries") or []):
            b = _parse_controller(c, item, f"heldout.baselines[{i}]", folder)
            if b[3] is not None:
                label = (item.get("label") if isinstance(item, Mapping) else None) or (
                    f"{b[0]}/{b[1]}" if b[1] else b[0])
                baselines.append(Baseline(b[0], b[1], b[2], str(label)))

    sweep = _parse_sweep(c, top["sweep"], folder) if "sweep" in top else None
    c.raise_if_any(TuneError)
    if samples is not None:
        sweep = sweep.with_samples(samples)
    if heldout_seed is not None and heldout_seed == sweep.seed:
        raise TuneError(f"{source}: heldout.seed: expected a seed other than the tuning sweep's ({sweep.seed}): the "
                        "held-out samples must be other samples")
    tune = Tune(name=name, sweep=sweep, controller=ctrl, preset=preset, settings=settings, space=space,
                objectives=objectives, constraints=constraints, sampler=sampler, seed=seed, startup_trials=startup,
                population=population, pruning=bool(pruning), trials=int(trials), heldout_seed=heldout_seed,
                heldout_samples=heldout_samples, baselines=tuple(baselines), description=description,
                source=source, raw=dict(data))
    _check_nominal(tune)
    return tune


def _parse_sweep(c: v.Checker, value: Any, folder: Path) -> Any:
    """The sweep to tune on: a built-in name, a path (relative to the tune file) or a mapping (its
    ``controllers`` are optional: each trial brings its own).
    """
    from uavrig.sweep import SweepError, load_sweep
    from uavrig.sweep.spec import Sweep

    try:
        if isinstance(value, Mapping):
            body = dict(value)
            body.setdefault("controllers", [{"controller": "lqr"}])
            return Sweep.from_dict(body, source=f"{c.source}: sweep", name="sweep", folder=folder)
        if not isinstance(value, str) or not value:
            c.fail("sweep", f"expected a built-in sweep name, a path to a sweep file or a sweep mapping, "
                            f"got {v.describe(value)}")
            return None
        if looks_like_path(value) and not Path(value).expanduser().is_absolute():
            value = str(folder / value)
        return load_sweep(value)
    except SweepError as exc:
        c.fail("sweep", str(exc).splitlines()[0])
        return None


def _parse_controller(c: v.Checker, value: Any, path: str, folder: Path
                      ) -> tuple[str, str | None, dict[str, Any], Any]:
    """``{controller, preset, settings}`` (settings: a mapping or a settings file); the class or None."""
    from uavrig.registry import RegistryError, load_controller_class, resolve_settings

    if isinstance(value, str):
        value = {"controller": value}
    e = c.mapping(value, path, required=("controller",), optional=("preset", "settings", "label"))
    ctrl = c.get(e, "controller", path, v.String(nonempty=True))
    preset = c.get(e, "preset", path, v.Nullable(v.String(nonempty=True)), default=None)
    settings: Any = e.get("settings", {})
    if ctrl is None:
        return "", None, {}, None
    try:
        cls = load_controller_class(ctrl)
    except RegistryError as exc:
        c.fail(f"{path}.controller", str(exc))
        return ctrl, preset, {}, None
    if isinstance(settings, str):
        from uavrig.registry import SettingsFileError, load_settings_file

        p = Path(settings).expanduser()
        try:
            sf = load_settings_file(p if p.is_absolute() else folder / p, controller=ctrl)
        except SettingsFileError as exc:
            c.fail(f"{path}.settings", str(exc))
            return ctrl, preset, {}, None
        preset = preset or sf.preset
        settings = dict(sf.settings)
    if not isinstance(settings, Mapping):
        c.fail(f"{path}.settings", f"expected a mapping of setting name to value, got {v.describe(settings)}")
        return ctrl, preset, {}, None
    try:
        resolve_settings(cls, preset)
    except RegistryError as exc:
        c.fail(f"{path}.preset", str(exc))
        return ctrl, preset, {}, None
    return ctrl, preset, copy.deepcopy(dict(settings)), cls


def known_settings(cls: Any) -> set[str] | None:
    """The setting names a controller declares in its settings class (None without one: its own
    ``check_settings`` decides, see :func:`_check_nominal`).
    """
    if getattr(cls, "settings_class", None) is not None:
        return set(v.setting_names(cls.settings_class))
    return None


def _number(c: v.Checker, e: Mapping[str, Any], key: str, path: str) -> float | None:
    return c.get(e, key, path, v.Number())


def _parse_param(c: v.Checker, spec: Any, path: str, name: str) -> Param | None:
    e = c.mapping(spec, path, optional=("low", "high", "log", "step", "int", "choices"))
    if not isinstance(spec, Mapping):
        return None
    if "choices" in e:
        extra = [k for k in e if k != "choices"]
        if extra:
            c.fail(f"{path}.{extra[0]}", "a setting takes either choices or a range (low, high), not both")
            return None
        ch = c.check(e["choices"], f"{path}.choices", v.ListOf(min_length=1, what="values"))
        return None if ch is None else Param(name, "choice", choices=tuple(ch))
    if "low" not in e or "high" not in e:
        c.fail(path, "expected a range {low, high} (log: true for a log scale, int: true for whole numbers) "
                     "or choices: [...]")
        return None
    low, high = _number(c, e, "low", path), _number(c, e, "high", path)
    log = c.get(e, "log", path, v.Boolean(), default=False)
    is_int = c.get(e, "int", path, v.Boolean(), default="step" in e)
    step = c.get(e, "step", path, v.Integer(lo=1), default=1)
    if low is None or high is None or log is None or is_int is None or step is None:
        return None
    if not low < high:
        c.fail(f"{path}.high", f"the range is empty: expected a number > low ({low:g}), got {high:g}")
        return None
    if log and low <= 0:
        c.fail(f"{path}.low", f"a log-scale range needs low > 0, got {low:g}")
        return None
    if is_int:
        if low != int(low) or high != int(high):
            c.fail(path, f"a whole-number range needs whole low and high, got {low:g} and {high:g}")
            return None
        if log and step != 1:
            c.fail(f"{path}.step", "a log-scale whole-number range takes step 1 only (Optuna's rule)")
            return None
        return Param(name, "int", low=int(low), high=int(high), log=bool(log), step=int(step))
    return Param(name, "float", low=float(low), high=float(high), log=bool(log))


def _parse_space(c: v.Checker, value: Any, cls: Any, settings: Mapping[str, Any], preset: str | None
                 ) -> tuple[Setting, ...]:
    if not isinstance(value, Mapping) or not value:
        c.fail("space", f"expected a mapping of setting key path (Q[0], R[1], N) to a range or choices, "
                        f"got {v.describe(value)}")
        return ()
    known = known_settings(cls)
    out: list[Setting] = []
    for key, spec in value.items():
        path = str(key)
        where = f"space.{path}"
        try:
            segments = parse_path(path)
        except PathError as exc:
            c.fail(where, str(exc))
            continue
        if known is not None and segments[0] not in known:
            c.fail(where, f"unknown setting '{segments[0]}' of controller '{cls.name or cls.__name__}' "
                          f"(its settings: {', '.join(sorted(known))})")
            continue
        if isinstance(spec, Mapping) and "shape" in spec:
            out.extend(_parse_shape(c, spec, where, path))
            continue
        p = _parse_param(c, spec, where, path)
        if p is not None:
            out.append(Setting(path, (p,)))
    return tuple(out)


def _parse_shape(c: v.Checker, spec: Mapping[str, Any], where: str, path: str) -> list[Setting]:
    shape = c.get(spec, "shape", where, v.Choice(SHAPES))
    if shape is None:
        return []
    args = _SHAPE_ARGS[shape]
    e = c.mapping(spec, where, required=args, optional=("shape",))
    params = []
    for a in args:
        if a in e:
            p = _parse_param(c, e[a], f"{where}.{a}", f"{path}.{a}")
            if p is not None and p.kind != "float":
                c.fail(f"{where}.{a}", "a shape parameter is a number range {low, high}")
                p = None
            if p is not None:
                params.append(p)
    if len(params) != len(args):
        return []
    bounds = {p.name.rsplit(".", 1)[1]: p for p in params}
    if shape == "pairs":
        if bounds["wn"].low <= 0:
            c.fail(f"{where}.wn.low", f"expected a natural frequency > 0 (rad/s), got {bounds['wn'].low:g}")
        if bounds["zeta"].low <= 0 or bounds["zeta"].high > 1:
            c.fail(f"{where}.zeta", "expected a damping ratio range inside (0, 1]")
        if bounds["spread"].low < 1:
            c.fail(f"{where}.spread.low", f"expected a ratio >= 1, got {bounds['spread'].low:g}")
    return [Setting(path, tuple(params), shape=shape)]


def parse_term(text: str) -> tuple[str, str] | None:
    """``"cvar90(settling_time)"`` -> ``("settling_time", "cvar90")``; a rate -> ``(rate, "")``; else None."""
    t = text.strip()
    if t in RATES or t in FAILURE_TERMS:
        return t, ""
    m = _TERM.match(t)
    if m and m.group(1) in STATISTICS and m.group(2) in METRICS:
        return m.group(2), m.group(1)
    return None


def _term_help() -> str:
    return (f"stat(metric) with stat one of {', '.join(STATISTICS)} and metric one of {', '.join(METRICS)}, "
            f"or one of {', '.join((*FAILURE_TERMS, *RATES))}")


def _parse_objective(c: v.Checker, value: Any, path: str) -> tuple[Term, ...]:
    if isinstance(value, str):
        value = {value: 1.0}
    if not isinstance(value, Mapping) or not value:
        c.fail(path, f"expected a mapping of term (cvar90(settling_time)) to weight, got {v.describe(value)}")
        return ()
    out = []
    for key, weight in value.items():
        where = f"{path}.{key}"
        parsed = parse_term(str(key))
        if parsed is None:
            c.fail(where, f"unknown objective term (expected {_term_help()})")
            continue
        w = c.check(weight, where, v.Number())
        if w is None:
            continue
        if parsed[0] in RATES:
            c.fail(where, f"{parsed[0]} is better when higher: minimize failure_rate instead")
            continue
        out.append(Term(str(key), float(w), parsed[0], parsed[1]))
    return tuple(out)


def _parse_objectives(c: v.Checker, value: Any) -> tuple[tuple[Term, ...], ...]:
    if isinstance(value, (list, tuple)):
        if len(value) < 2:
            c.fail("objective", "a list of objectives (a Pareto front) needs at least two; give one as a mapping")
            return ()
        return tuple(_parse_objective(c, item, f"objective[{i}]") for i, item in enumerate(value))
    return (_parse_objective(c, value, "objective"),)


def _parse_constraints(c: v.Checker, value: Any) -> tuple[Constraint, ...]:
    if isinstance(value, str):
        value = [value]
    seq = c.sequence(value, "constraints", "constraints such as 'success_rate >= 0.95'")
    out = []
    for i, item in enumerate(seq or []):
        where = f"constraints[{i}]"
        m = _CONSTRAINT.match(str(item)) if isinstance(item, str) else None
        if m is None:
            c.fail(where, f"expected 'NAME >= NUMBER' or 'NAME <= NUMBER' (e.g. success_rate >= 0.95), "
                          f"got {v.describe(item)}")
            continue
        parsed = parse_term(m.group(1))
        if parsed is None or parsed[0] in FAILURE_TERMS:
            c.fail(where, f"unknown metric '{m.group(1)}' (expected one of {', '.join(RATES)}, or {_term_help()})")
            continue
        try:
            bound = float(m.group(3))
        except ValueError:
            c.fail(where, f"expected a number after {m.group(2)}, got {m.group(3)!r}")
            continue
        out.append(Constraint(str(item), parsed[0], parsed[1], m.group(2), bound))
    return tuple(out)


# --- settings of a trial ------------------------------------------------------------------------------------


def pair_poles(wn: float, zeta: float, spread: float, Ts: float, n: int = 10) -> list[str]:
    """``n`` discrete poles (for the period ``Ts``) of n / 2 damped pairs: pair k has the natural frequency
    ``wn * spread**k`` and the damping ratio ``zeta`` (zeta = 1: a real pole, doubled: two real poles
    ``wn * spread**k`` and ``wn * spread**k * 1.05`` so that no pole repeats). As "a+bj" strings.
    """
    out: list[str] = []
    for k in range(n // 2):
        w = wn * spread**k * (1.0 + 0.02 * k * (spread == 1.0))  # equal pairs would repeat: keep them apart
        if zeta >= 1.0:
            s = [complex(-w), complex(-w * 1.05)]
        else:
            wd = w * math.sqrt(1.0 - zeta * zeta)
            s = [complex(-zeta * w, wd), complex(-zeta * w, -wd)]
        for si in s:
            z = complex(math.e) ** (si * Ts)
            out.append(f"{z.real:.12g}{z.imag:+.12g}j")
    return out


def trial_settings(tune: Tune, values: Mapping[str, Any]) -> dict[str, Any]:
    """The controller settings of one trial: the entry's settings over the preset's, each searched value set
    at its key path (a shape's parameters make its setting), as plain YAML-friendly values.

    Raises:
        PathError: a key path that does not fit the preset's settings (e.g. ``Q[3]`` of a scalar Q).

    """
    from uavrig.registry import load_controller_class, merge_settings, resolve_settings

    cls = load_controller_class(tune.controller)
    _preset, base = resolve_settings(cls, tune.preset)
    full = _plain(merge_settings(base, tune.settings))
    changed: dict[str, Any] = copy.deepcopy(dict(tune.settings))
    for s in tune.space:
        if s.shape == "pairs":
            args = {p.name.rsplit(".", 1)[1]: float(values[p.name]) for p in s.params}
            Ts = float(full.get("poles_Ts", 0.05))
            value: Any = pair_poles(args["wn"], args["zeta"], args["spread"], Ts)
            full["poles_Ts"] = Ts
            changed["poles_Ts"] = Ts
        else:
            value = _plain(values[s.params[0].name])
        set_path(full, s.path, value)
        top = str(parse_path(s.path)[0])
        changed[top] = copy.deepcopy(full[top])
    return _plain(changed)


def _plain(value: Any) -> Any:
    """NumPy values and tuples as plain Python (lists, floats, ints): YAML- and JSON-friendly."""
    import numpy as np

    if isinstance(value, Mapping):
        return {str(k): _plain(x) for k, x in value.items()}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(x) for x in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, complex):
        return f"{value.real:.12g}{value.imag:+.12g}j"
    return value


def nominal_values(tune: Tune) -> dict[str, Any]:
    """Every parameter at its nominal value (:meth:`Param.nominal`)."""
    return {p.name: p.nominal() for p in tune.params}


def _check_nominal(tune: Tune) -> None:
    """The settings of a trial at the nominal values must fit the preset's settings (key paths) and be
    accepted by the controller's settings check (values, types), before any run.
    """
    from uavrig.registry import load_controller_class, merge_settings, resolve_settings

    try:
        settings = trial_settings(tune, nominal_values(tune))
    except PathError as exc:
        for s in tune.space:  # the setting whose key path does not fit, tried alone
            try:
                trial_settings(dataclasses.replace(tune, space=(s,)), nominal_values(tune))
            except PathError as alone:
                raise TuneError(f"{tune.source}: space.{s.path}: {alone}") from alone
        raise TuneError(f"{tune.source}: space: {exc}") from exc
    cls = load_controller_class(tune.controller)
    _p, base = resolve_settings(cls, tune.preset)
    Ts = float(tune.sweep.base.get("Ts", 0.05))
    nominal = nominal_values(tune)
    for s in tune.space:  # each setting alone first, so that a refusal names its key path
        alone = dataclasses.replace(tune, space=(s,))
        try:
            cls.check_settings(merge_settings(base, trial_settings(alone, nominal)), Ts=Ts)
        except (ValueError, TypeError, KeyError) as exc:
            raise TuneError(f"{tune.source}: space.{s.path}: {_text(exc)}") from exc
    try:
        cls.check_settings(merge_settings(base, settings), Ts=Ts)
    except (ValueError, TypeError, KeyError) as exc:
        raise TuneError(f"{tune.source}: controller.settings (with the space at its nominal values): "
                        f"{_text(exc)}") from exc


def _text(exc: BaseException) -> str:
    return v.one_line(str(exc).splitlines() or [str(exc)])


def describe_tune(tune: Tune) -> dict[str, Any]:
    """A JSON-able summary of the tune (what the manifest and the report show)."""
    return {
        "name": tune.name, "description": tune.description, "source": tune.source,
        "sweep": tune.sweep.name, "samples": tune.sweep.n_samples, "sweep_seed": tune.sweep.seed,
        "controller": tune.controller, "preset": tune.preset, "settings": _plain(dict(tune.settings)),
        "space": {p.name: dataclasses.asdict(p) for p in tune.params},
        "objectives": [[{"term": t.text, "weight": t.weight} for t in obj] for obj in tune.objectives],
        "constraints": [k.text for k in tune.constraints],
        "sampler": tune.sampler, "seed": tune.seed, "pruning": tune.pruning,
        "heldout": None if tune.heldout_seed is None else {
            "seed": tune.heldout_seed, "samples": tune.heldout_sweep().n_samples,
            "baselines": [b.label for b in tune.baselines]},
    }


__all__ = ["Tune", "TuneError", "Param", "Setting", "Term", "Constraint", "Baseline", "load_tune", "builtin_tunes",
           "trial_settings", "pair_poles", "nominal_values", "describe_tune", "known_settings", "parse_term",
           "STATISTICS", "RATES", "SAMPLERS"]
