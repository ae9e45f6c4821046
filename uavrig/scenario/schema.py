"""Scenarios: what a closed-loop run does (duration, start, reference, sensors, disturbances,
parameter changes, seed, controller presets), loaded from YAML into frozen dataclasses.

Every value is checked when the file is read. A bad file is refused with every problem at once, on
one line (the first, then "(and N more problems: ...)"), each naming the key path and what was
expected, for example::

    scenarios/x.yaml: reference.steps[1].t: expected a time > the previous entry's t (2.0), got 1.0

The schema, with units and defaults, is documented in ``docs/scenarios.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig import coords
from uavrig.errors import InputError
from uavrig.params import Params, ParamsError, hover_problem
from uavrig.realism import settings as _realism
from uavrig.realism.sensors import ENCODER_RESOLUTIONS, SensorModel
from uavrig.resources import builtin_files, scenarios_dir
from uavrig.scenario.references import ScenarioReference, StepReference, Waypoint, WaypointReference
from uavrig.timegrid import INTEGRATOR_DEFAULT, INTEGRATORS, PHYSICS_TIMESTEP_DEFAULT, TS_DEFAULT  # noqa: F401
from uavrig.validate import MISSING as _MISSING
from uavrig.validate import (
    Boolean,
    Checker,
    Choice,
    Integer,
    ListOf,
    Number,
    String,
    describe,
    join_path,
    named_numbers,
    read_named_yaml,
)

__all__ = [
    "ControllerChoice", "LoadImpulse", "Scenario", "ScenarioError", "builtin_scenarios", "list_scenarios",
    "load_scenario", "with_shaping",
]

MAX_DURATION = 3600.0  # [s]; longer runs are almost certainly a unit mistake

# Initial states are refused outside these (a start outside them is not a meaningful experiment).
_ANGLE_LIMIT = math.pi / 2
_RATE_LIMIT = 10.0


class ScenarioError(InputError, ValueError):
    """A scenario file is malformed; each line names the file, the key path and what was expected."""


# --- disturbances and controller choices -------------------------------------------------------------


@dataclass(frozen=True)
class LoadImpulse:
    """A force on the load's centre of mass, constant from t to t + duration.

    Attributes:
        t: Start time [s].
        duration: How long it acts [s].
        force: (Fx, Fz) [N] in the plane of the rig (Fz up, i.e. along the thesis's y).

    """

    t: float
    duration: float
    force: tuple[float, float]


@dataclass(frozen=True)
class ControllerChoice:
    """Per-controller choice in a scenario: the preset to use and settings that override it."""

    preset: str | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    """A closed-loop experiment. See ``docs/scenarios.md`` for every key of the YAML form.

    A scenario holds its data once: ``raw``, the mapping of the YAML form. Every other attribute is
    that mapping's checked reading, made when the scenario is built (``Scenario(raw, source=...)``
    checks every value like a file's and raises :class:`ScenarioError` with the key path) and never
    set apart from it. A change is a new scenario from changed data: :meth:`replace`.

    Attributes:
        raw: The scenario's data, as written in the file (or given to :meth:`from_dict`).
        source: Where the data came from, named in every error ("" if built in code).
        name: Short name (``name`` in the data, else the name given when building, e.g. the file's stem).
        description: One line for ``uavrig list``.
        duration: Simulated time [s].
        x0: Initial state (8,), thesis order.
        reference: The position reference (steps or timed waypoints).
        sensors: The sensor model.
        disturbances: Force impulses on the load.
        params: Rig parameters (Table 1 with the scenario's overrides applied); used by plant and design.
        param_overrides: The overrides as written in the file.
        seed: Seed of the run's random generator (sensor noise).
        controllers: Preset choice and settings per controller name.
        Ts: Controller sample period [s].
        physics_timestep: MuJoCo step [s] (Ts must be a whole multiple of it); the analytic plant's step.
        integrator: MuJoCo integrator; the analytic plant's (``RK4`` or ``Euler``).
        plant: ``"mujoco"`` (the MJCF, default) or ``"analytic"`` (the Lagrangian model integrated
            directly, :mod:`uavrig.model.analytic_plant`; needed for ``params.errata``).
        motor_limit: Clip each motor to 0..thrust_max (default) or not (``physics.motor_limit: false``,
            an unlimited actuator; analytic plant only).
        realism: Motors, timing, sensor faults and travel safety of the real rig (:mod:`uavrig.realism.settings`;
            all default: the ideal rig).

    """

    raw: Mapping[str, Any] = field(compare=False, repr=False)
    source: str = ""
    name: str = "scenario"
    duration: float = field(init=False)
    reference: ScenarioReference = field(init=False)
    description: str = field(init=False)
    x0: tuple[float, ...] = field(init=False)
    sensors: SensorModel = field(init=False)
    disturbances: tuple[LoadImpulse, ...] = field(init=False)
    params: Params = field(init=False)
    param_overrides: Mapping[str, Any] = field(init=False)
    seed: int = field(init=False)
    controllers: Mapping[str, ControllerChoice] = field(init=False)
    Ts: float = field(init=False)
    physics_timestep: float = field(init=False)
    integrator: str = field(init=False)
    plant: str = field(init=False)
    motor_limit: bool = field(init=False)
    realism: _realism.Realism = field(init=False)

    def __post_init__(self) -> None:
        for key, value in _parse(self.raw, self.source or "<scenario>", default_name=self.name).items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "raw", dict(self.raw))  # a copy: the caller's mapping may change later

    @property
    def n_steps(self) -> int:
        """Number of controller samples: duration / Ts."""
        return int(round(self.duration / self.Ts))

    @property
    def substeps(self) -> int:
        """Physics steps per controller sample: Ts / physics_timestep."""
        return int(round(self.Ts / self.physics_timestep))

    def choice(self, controller: str) -> ControllerChoice:
        """The scenario's preset/settings for ``controller`` (empty when it names none)."""
        return self.controllers.get(controller, ControllerChoice())

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "<scenario>", name: str | None = None) -> Scenario:
        """Build and check a scenario from a mapping (as read from YAML); ``source`` names it in errors."""
        return cls(data, source=source, name=name or "scenario")

    def replace(self, **changes: Any) -> Scenario:
        """The scenario with some values changed, checked like a file's (the one way to change one).

        Each keyword is a key of the YAML form (``duration``, ``seed``, ``initial_state``,
        ``reference``, ``params``, ``sensors``, ``actuators``, ...: docs/scenarios.md) with a value of
        that form, or one of the attributes ``x0`` (8 numbers), ``params`` (a :class:`~uavrig.params.Params`
        or a mapping of overrides), ``physics_timestep`` and ``integrator``. The data is changed and
        read again, so the result holds its data once and a bad value raises :class:`ScenarioError`
        naming its key path, e.g. ``scenario3: duration: expected seconds > 0 ..., got -5``.
        """
        data = dict(self.raw)
        for key, value in changes.items():
            _put(data, key, value, self.source or self.name)
        try:
            return Scenario(data, source=self.source, name=self.name)
        except ScenarioError as exc:  # the scenario was valid: the changed values are what is wrong
            given = ", ".join(changes)
            note = "; x0 is the file's initial_state" if "x0" in changes else ""
            raise ScenarioError(f"{exc} (a value given to Scenario.replace: {given}{note})") from None


def _put(data: dict[str, Any], key: str, value: Any, source: str) -> None:
    """Write one change of :meth:`Scenario.replace` into the data (the YAML form)."""
    if key == "x0":
        data["initial_state"] = [float(v) for v in value]
    elif key == "params" and isinstance(value, Params):
        data["params"] = value.changes()
    elif key in ("physics_timestep", "integrator"):
        physics = dict(data.get("physics") or {})
        physics["timestep" if key == "physics_timestep" else "integrator"] = value
        data["physics"] = physics
    elif key in _TOP_KEYS:
        data[key] = value
    else:
        raise ScenarioError(f"{source}: {key}: not a scenario key (expected one of {', '.join(_TOP_KEYS)}, x0, "
                            "physics_timestep or integrator)")


# --- loading -----------------------------------------------------------------------------------------


def with_shaping(sc: Scenario, shaping: str | Mapping[str, Any]) -> Scenario:
    """The scenario with its reference shaped (``reference.shaping`` replaced; see docs/scenarios.md).

    The result is named ``<name>-<shaping>`` (a different run from the unshaped one); its values are
    checked like a file's, so a bad shaping raises ScenarioError naming ``reference.shaping``.
    """
    label = shaping if isinstance(shaping, str) else (
        str(shaping.get("type", "shaped")) if isinstance(shaping, Mapping) else "shaped")
    if isinstance(shaping, Mapping) and "type" not in shaping and {"x", "y"} & set(shaping):  # per axis
        label = "-".join(f"{ax}{v if isinstance(v, str) else (v or {}).get('type', 'shaped')}"
                         for ax, v in shaping.items() if isinstance(v, (str, Mapping)))
    reference = {**dict(sc.raw.get("reference") or {}), "shaping": shaping}
    return sc.replace(reference=reference, name=f"{sc.name}-{label}")


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenario files by name (the YAML files in :func:`uavrig.resources.scenarios_dir`)."""
    return builtin_files(scenarios_dir())


def list_scenarios() -> list[tuple[str, str]]:
    """(name, description) of every built-in scenario (a broken file shows its error as description)."""
    out = []
    for name, path in builtin_scenarios().items():
        try:
            out.append((name, load_scenario(path).description))
        except ScenarioError as exc:
            out.append((name, f"(invalid: {str(exc).splitlines()[0]})"))
    return out


def load_scenario(spec: str | Path | Scenario) -> Scenario:
    """A scenario from a built-in name (``scenario3``), a path to a YAML file, or a Scenario (returned as is).

    Raises:
        ScenarioError: unknown name (the message lists the built-in ones), unreadable file or bad values.

    """
    if isinstance(spec, Scenario):
        return spec
    data, source, path = read_named_yaml(spec, builtin_scenarios, what="scenario", error=ScenarioError)
    return Scenario(data, source=source, name=path.stem)


# --- checking ----------------------------------------------------------------------------------------

_TOP_KEYS = (
    "name", "description", "duration", "initial_state", "reference", "sensors", "disturbances",
    "params", "seed", "controllers", "Ts", "physics", "plant", *_realism.TOP_KEYS,
)
#: The plants a scenario may run on (``plant:``) and the analytic plant's integrators.
PLANTS: tuple[str, ...] = ("mujoco", "analytic")
ANALYTIC_INTEGRATORS: tuple[str, ...] = ("RK4", "Euler")


def _parse(data: Any, source: str, *, default_name: str) -> dict[str, Any]:
    """The checked reading of a scenario's data: each derived attribute of :class:`Scenario` by name."""
    c = Checker(source)
    if data is None:
        raise ScenarioError(f"{source}: the file is empty (expected a mapping with at least duration and reference)")
    top = c.mapping(data, "", required=("duration", "reference"), optional=[k for k in _TOP_KEYS if k not in (
        "duration", "reference")])

    name = c.get(top, "name", "", String(), default=default_name) or default_name
    description = c.get(top, "description", "", String(), default="") or ""
    duration = c.get(top, "duration", "", Number(lo=0.0, lo_open=True, hi=MAX_DURATION, what="seconds"))

    # parameters first: the travel limits bound the initial state and the reference
    params = Params()
    overrides: dict[str, Any] = {}
    if "params" in top:
        raw = top["params"]
        try:
            params = Params().with_overrides(raw, source=f"{source}: params")
            overrides = dict(raw)
        except ParamsError as exc:
            c.errors.extend(exc.problems)
        else:
            problem = hover_problem(params)
            if problem:
                c.fail("params.thrust_max", problem)
    travel = params.travel

    Ts = c.get(top, "Ts", "", Number(lo=0.0, lo_open=True, hi=1.0, what="controller sample period, s"),
               default=TS_DEFAULT)
    timestep, integrator, motor_limit = PHYSICS_TIMESTEP_DEFAULT, INTEGRATOR_DEFAULT, True
    plant = c.get(top, "plant", "", Choice(PLANTS), default="mujoco")
    if "physics" in top:
        ph = c.mapping(top["physics"], "physics", optional=("timestep", "integrator", "motor_limit"))
        timestep = c.get(ph, "timestep", "physics", Number(lo=0.0, lo_open=True, hi=0.01, what="MuJoCo step, s"),
                         default=PHYSICS_TIMESTEP_DEFAULT)
        integrator = c.get(ph, "integrator", "physics",
                           Choice(ANALYTIC_INTEGRATORS if plant == "analytic" else INTEGRATORS),
                           default=INTEGRATOR_DEFAULT)
        motor_limit = c.get(ph, "motor_limit", "physics", Boolean(), default=True)
    if plant == "mujoco" and params.errata:
        c.fail("params.errata", f"the MuJoCo plant cannot represent the thesis's errata {list(params.errata)}; "
               "set plant: analytic")
    if plant == "mujoco" and motor_limit is False:
        c.fail("physics.motor_limit", "an unlimited actuator (false) needs plant: analytic")
    if Ts is not None and timestep is not None:
        ratio = Ts / timestep
        if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
            c.fail("Ts", f"expected a whole multiple of physics.timestep ({timestep:g} s), got {Ts:g}")
    if duration is not None and Ts is not None and duration < Ts:
        c.fail("duration", f"expected at least one sample period Ts ({Ts:g} s), got {duration:g}")

    x0 = _parse_initial_state(c, top.get("initial_state", _MISSING), travel)
    start = (x0[0], x0[1]) if x0 is not None else (0.0, 0.0)
    reference = _parse_reference(c, top["reference"], start, travel, duration, params) if "reference" in top else None
    sensors = _parse_sensors(c, top["sensors"]) if "sensors" in top else SensorModel()
    disturbances = _parse_disturbances(c, top["disturbances"], duration, timestep) if "disturbances" in top else ()

    seed = c.get(top, "seed", "", Integer(lo=0), default=0)
    controllers = _parse_controllers(c, top["controllers"]) if "controllers" in top else {}
    realism = _realism.parse(c, top, Ts=Ts, travel=travel, hover_per_motor=0.5 * params.hover_thrust, source=source)

    if plant == "analytic" and realism is not None and realism.motor_tau > 0:
        c.fail("actuators.motor_tau", "a motor lag needs plant: mujoco (the analytic plant has none)")
    c.raise_if_any(ScenarioError)
    assert seed is not None and duration is not None and reference is not None and x0 is not None
    assert Ts is not None and timestep is not None and integrator is not None
    return dict(
        name=name, description=description, duration=duration, x0=tuple(x0), reference=reference,
        sensors=sensors, disturbances=disturbances, params=params, param_overrides=overrides, seed=seed,
        controllers=controllers, Ts=Ts, physics_timestep=timestep, integrator=integrator,
        plant=plant, motor_limit=bool(motor_limit), realism=realism,
    )


def _parse_initial_state(c: Checker, value: Any, travel: float) -> list[float] | None:
    if value is _MISSING:
        return [0.0] * coords.NX
    limits = [travel, travel, _ANGLE_LIMIT, _ANGLE_LIMIT] + [_RATE_LIMIT] * 4
    whats = ["m, inside the travel", "m, inside the travel", "rad", "rad", "m/s", "m/s", "rad/s", "rad/s"]
    return _named_numbers(
        c, value, "initial_state", coords.STATE_NAMES, example="{phi: 0.3}",
        bounds=lambda i: {"lo": -limits[i], "hi": limits[i], "lo_open": True, "hi_open": True,
                          "what": f"{coords.STATE_NAMES[i]}, {whats[i]}"},
    )


def _named_numbers(
    c: Checker, value: Any, path: str, names: Sequence[str], *, example: str, bounds: Any, note: str = ""
) -> list[float] | None:
    """One number per name (:func:`uavrig.validate.named_numbers`); ``bounds(i)`` gives the
    :class:`~uavrig.validate.Number` limits of entry i.
    """
    return named_numbers(c, value, path, names, lambda i: Number(**bounds(i)), example=example, note=note)


def _has_unknown(value: Mapping[str, Any], known: Sequence[str]) -> bool:
    return any(k not in known for k in value)


def _parse_points(c: Checker, value: Any, path: str, travel: float, duration: float | None) -> list[Waypoint] | None:
    """Entries {t, x, y} with strictly increasing t within the duration and x, y inside the travel."""
    seq = c.sequence(value, path, "{t, x, y} entries")
    if seq is None:
        return None
    if not seq:
        c.fail(path, "expected at least one {t, x, y} entry, got an empty list")
        return None
    points: list[Waypoint] = []
    ok = True
    t_spec = Number(lo=0.0, hi=duration, what="s, within the duration")
    xy_spec = Number(lo=-travel, hi=travel, lo_open=True, hi_open=True, what=f"m, inside the travel of +-{travel:g} m")
    prev_t: float | None = None
    for i, item in enumerate(seq):
        p = join_path(path, i)
        entry = c.mapping(item, p, required=("t", "x", "y"))
        if not isinstance(item, Mapping) or any(k not in entry for k in ("t", "x", "y")):
            ok = False
            continue
        t = c.get(entry, "t", p, t_spec)
        x = c.get(entry, "x", p, xy_spec)
        y = c.get(entry, "y", p, xy_spec)
        if t is not None and prev_t is not None and t <= prev_t:
            c.fail(join_path(p, "t"), f"expected a time > the previous entry's t ({prev_t:g}), got {t:g}")
            t = None
        if t is None or x is None or y is None:
            ok = False
            continue
        prev_t = t
        points.append(Waypoint(t, x, y))
    return points if ok else None


def _parse_reference(
    c: Checker, value: Any, start: tuple[float, float], travel: float, duration: float | None, params: Params
) -> ScenarioReference | None:
    ref = c.mapping(value, "reference", optional=("steps", "waypoints", "shaping"))
    if not isinstance(value, Mapping):
        return None
    if ("steps" in ref) == ("waypoints" in ref):
        if not _has_unknown(value, ("steps", "waypoints", "shaping")):
            c.fail("reference", "expected exactly one of 'steps' (a list of {t, x, y}) or 'waypoints' "
                                f"(a list of {{t, x, y}}), got {'both' if ref.keys() - {'shaping'} else 'neither'}")
        return None
    target: ScenarioReference | None
    if "steps" in ref:
        steps = _parse_points(c, ref["steps"], "reference.steps", travel, duration)
        target = StepReference(tuple(steps), start) if steps else None
    else:
        pts = _parse_points(c, ref["waypoints"], "reference.waypoints", travel, duration)
        target = WaypointReference(tuple(pts), start) if pts else None
    if "shaping" not in ref or target is None:
        return target
    return _parse_shaping(c, ref["shaping"], target, params)


_SHAPER_KEYS = ("type", "mode", "omega", "zeta", "tolerance", "axes")
_MIN_JERK_KEYS = ("type", "v_max", "a_max", "thrust_margin")
_SWING_FREE_KEYS = (*_MIN_JERK_KEYS, "mode", "omega", "zeta")


def _parse_shaping(c: Checker, value: Any, target: ScenarioReference, params: Params) -> ScenarioReference | None:
    """``reference.shaping``: a name (none, zv, zvd, ei, min-jerk), a mapping with ``type`` and options,
    or a mapping of axes (``x``, ``y``) to either of those (a generator per axis).
    """
    from uavrig.scenario import shaping

    path = "reference.shaping"
    if isinstance(value, Mapping) and "type" not in value and any(ax in value for ax in shaping.AXES):
        return _parse_per_axis(c, value, target, params)
    return _parse_one_shaping(c, value, path, target, params)


def _parse_per_axis(c: Checker, value: Mapping, target: ScenarioReference, params: Params) -> ScenarioReference | None:
    """``reference.shaping: {x: ..., y: ...}``: each axis its own generator (a missing axis: ``none``)."""
    from uavrig.scenario import shaping

    path = "reference.shaping"
    m = c.mapping(value, path, optional=shaping.AXES)
    parts = {}
    for ax in shaping.AXES:
        projected = shaping.project(target, ax)
        if ax not in m:
            parts[ax] = projected
            continue
        part = _parse_one_shaping(c, m[ax], join_path(path, ax), projected, params, axis=ax)
        if part is None:
            return None
        parts[ax] = part
    if all(getattr(p, "kind", "") in ("steps", "waypoints") for p in parts.values()):
        return target  # every axis as given
    return shaping.PerAxisReference(target, parts["x"], parts["y"])


def _parse_one_shaping(c: Checker, value: Any, path: str, target: ScenarioReference, params: Params,
                       axis: str | None = None) -> ScenarioReference | None:
    """One generator at ``path``: a name or a mapping with ``type``; ``axis`` set inside a per-axis mapping
    (which has no ``axes`` key: the axis is the key above it).
    """
    from uavrig.scenario import shaping

    spec = {"type": value} if isinstance(value, str) else value
    if not isinstance(spec, Mapping):
        extra = "" if axis else ", or a mapping of axes (x, y) to those"
        c.fail(path, f"expected one of {', '.join(shaping.SHAPINGS)} or a mapping with 'type' and its options{extra}")
        return None
    kind = c.get(spec, "type", path, Choice(shaping.SHAPINGS))
    if kind is None:
        if "type" not in spec:
            c.fail(join_path(path, "type"), f"missing required value (one of {', '.join(shaping.SHAPINGS)})")
        return None
    if kind == "none":
        c.mapping(spec, path, optional=("type",))
        return target
    if kind in ("min-jerk", "swing-free"):
        m = c.mapping(spec, path, optional=_MIN_JERK_KEYS if kind == "min-jerk" else _SWING_FREE_KEYS)
        v_max = c.get(m, "v_max", path, Number(lo=0.0, lo_open=True, what="m/s"), default=shaping.MIN_JERK_V_MAX)
        a_max = c.get(m, "a_max", path, Number(lo=0.0, lo_open=True, what="m/s^2"), default=shaping.MIN_JERK_A_MAX)
        margin = c.get(m, "thrust_margin", path, Number(lo=0.0, hi=1.0, lo_open=True, what="fraction"))
        if "thrust_margin" in m and "a_max" in m:
            c.fail(join_path(path, "thrust_margin"), "give a_max or thrust_margin, not both")
            return None
        if v_max is None or a_max is None or ("thrust_margin" in m and margin is None):
            return None
        if margin is not None:
            a_max = margin * shaping.climb_acceleration(params)
        if kind == "min-jerk":
            return shaping.MinJerkReference(target, v_max, a_max)
        found = _mode(c, m, path, params)
        if found is None:
            return None
        omega, zeta, mode = found
        return shaping.SwingFreeReference(target, v_max, a_max, omega=omega, zeta=zeta, mode=mode)
    m = c.mapping(spec, path, optional=_SHAPER_KEYS if axis is None else tuple(k for k in _SHAPER_KEYS if k != "axes"))
    found = _mode(c, m, path, params)
    tol = c.get(m, "tolerance", path, Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True, what="fraction"),
                default=shaping.EI_TOLERANCE)
    axes = c.get(m, "axes", path, ListOf(Choice(shaping.AXES), min_length=1),
                 default=shaping.AXES if axis is None else (axis,))
    if "tolerance" in m and kind != "ei":
        c.fail(join_path(path, "tolerance"), f"only the EI shaper has a tolerance, not {kind}")
    if None in (found, tol, axes):
        return None
    if len(set(axes)) != len(axes):
        c.fail(join_path(path, "axes"), f"expected each axis once, got {list(axes)}")
        return None
    w, z, mode = found
    return shaping.ShapedReference(target, shaping.make_shaper(kind, w, z, tolerance=tol), axes=tuple(axes),
                                   mode=mode)


def _mode(c: Checker, m: Mapping, path: str, params: Params) -> tuple[float, float, str] | None:
    """(omega, zeta, where they came from) of the load's mode: ``mode`` (pendulum or open-rig) or a
    given ``omega`` and/or ``zeta``; None when a value was refused.
    """
    from uavrig.scenario import shaping

    mode = c.get(m, "mode", path, Choice(shaping.MODES), default="pendulum")
    omega = c.get(m, "omega", path, Number(lo=0.0, lo_open=True, hi=1000.0, what="rad/s"))
    zeta = c.get(m, "zeta", path, Number(lo=0.0, hi=1.0, hi_open=True, what="damping ratio"))
    if mode is None or ("omega" in m and omega is None) or ("zeta" in m and zeta is None):
        return None
    w0, z0 = shaping.pendulum_mode(params) if mode == "pendulum" else shaping.open_rig_mode(params)
    w, z = (omega if omega is not None else w0), (zeta if zeta is not None else z0)
    return w, z, (mode if omega is None and zeta is None else "given")


def _per_output(c: Checker, value: Any, path: str, what: str) -> list[float] | None:
    """Four non-negative numbers, as a list [x, y, theta, phi] or a mapping (missing names = 0)."""
    return _named_numbers(c, value, path, coords.OUTPUT_NAMES, example="{x: 0.001}", note=what,
                          bounds=lambda _i: {"lo": 0.0, "what": what})


def _parse_sensors(c: Checker, value: Any) -> SensorModel:
    s = c.mapping(value, "sensors", optional=("noise_std", "quantization", *_realism.SENSOR_KEYS))
    noise = [0.0] * 4
    res = [0.0] * 4
    if "noise_std" in s:
        noise = _per_output(c, s["noise_std"], "sensors.noise_std", "standard deviation in m or rad") or noise
    if "quantization" in s:
        q = s["quantization"]
        if q is True or q == "encoders":
            res = [ENCODER_RESOLUTIONS[n] for n in coords.OUTPUT_NAMES]
        elif q is False or q is None:
            pass
        elif isinstance(q, Mapping):
            res = _per_output(c, q, "sensors.quantization", "resolution in m or rad, 0 = none") or res
        else:
            c.fail("sensors.quantization", "expected true/'encoders' (the rig's encoders), false, or a mapping of "
                                           f"resolutions like {{x: 6.25e-6}}, got {describe(q)}")
    return SensorModel(tuple(noise), tuple(res))  # type: ignore[arg-type]


def _parse_disturbances(
    c: Checker, value: Any, duration: float | None, timestep: float | None
) -> tuple[LoadImpulse, ...]:
    seq = c.sequence(value, "disturbances", "{type: load_impulse, t, duration, force: [Fx, Fz]} entries")
    if seq is None:
        return ()
    out = []
    for i, item in enumerate(seq):
        p = join_path("disturbances", i)
        d = c.mapping(item, p, required=("t", "duration", "force"), optional=("type",))
        if not isinstance(item, Mapping):
            continue
        kind = c.get(d, "type", p, String(), default="load_impulse")
        if kind is not None and kind != "load_impulse":
            c.fail(join_path(p, "type"), f"expected 'load_impulse' (the only disturbance kind), got {kind!r}")
        t = c.get(d, "t", p, Number(lo=0.0, hi=duration, hi_open=True, what="s, within the run"))
        dur = c.get(d, "duration", p, Number(lo=0.0, lo_open=True, what="s"))
        if t is not None and dur is not None and timestep is not None and \
                round((t + dur) / timestep) - round(t / timestep) < 1:
            # the loop rounds start and end to the physics step grid (uavrig.sim): this push would vanish
            c.fail(join_path(p, "duration"), f"expected a push lasting at least one physics step ({timestep:g} s) "
                                         f"once its start and end are rounded to that step, got {dur:g}")
            dur = None
        force = None
        if "force" in d:
            f = c.sequence(d["force"], join_path(p, "force"), "2 numbers [Fx, Fz] in N")
            if f is not None and len(f) != 2:
                c.fail(join_path(p, "force"), f"expected 2 numbers [Fx, Fz] in N, got {len(f)}")
            elif f is not None:
                fx = c.check(f[0], join_path(p, "force") + "[0]", Number(lo=-1000, hi=1000, what="N"))
                fz = c.check(f[1], join_path(p, "force") + "[1]", Number(lo=-1000, hi=1000, what="N"))
                force = (fx, fz) if fx is not None and fz is not None else None
        if t is not None and dur is not None and force is not None:
            out.append(LoadImpulse(t, dur, force))
    return tuple(out)


def _parse_controllers(c: Checker, value: Any) -> dict[str, ControllerChoice]:
    if not isinstance(value, Mapping):
        c.fail("controllers", f"expected a mapping of controller name to {{preset, settings}}, got {describe(value)}")
        return {}
    out = {}
    for name, entry in value.items():
        p = join_path("controllers", str(name))
        e = c.mapping(entry, p, optional=("preset", "settings"))
        if not isinstance(entry, Mapping):
            continue
        preset = c.get(e, "preset", p, String(), default=None)
        settings: Mapping[str, Any] = {}
        if "settings" in e:
            if isinstance(e["settings"], Mapping):
                settings = dict(e["settings"])
            else:
                c.fail(join_path(p, "settings"),
                       f"expected a mapping of setting name to value, got {describe(e['settings'])}")
        out[str(name)] = ControllerChoice(preset, settings)
    return out
