"""The realism settings of a scenario: its ``actuators:``, ``timing:`` and ``safety:`` sections and the
``sensors:`` keys beyond noise and quantization, checked key by key (``docs/scenarios.md``).

Pure data, no MuJoCo: reading a scenario stays light. :class:`uavrig.realism.rig.RealRig` turns a
:class:`Realism` into the models; every default is the ideal rig, and a scenario whose settings are
all default runs exactly as it did before these keys existed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

from uavrig import coords
from uavrig.realism.actuators import (
    INTERPOLATIONS,
    EscChainSettings,
    EscCommand,
    TableThrustMap,
    ThrustMap,
    ThrustMapError,
    eq18,
)
from uavrig.realism.measurement import EncoderModel
from uavrig.realism.supervisor import SupervisorSettings
from uavrig.validate import Checker, Choice, Number, Spec, String, describe, join_path, named_numbers, spec_of

#: Top-level scenario sections this module reads.
TOP_KEYS: tuple[str, ...] = ("actuators", "timing", "safety")
#: Keys of ``sensors:`` this module reads (noise_std and quantization are the sensor model's).
SENSOR_KEYS: tuple[str, ...] = ("offset", "scale_error", "absolute_angles", "mount_angle", "dropout",
                                "dropout_outputs")
ACTUATOR_KEYS: tuple[str, ...] = ("thrust_map", "interpolation", "thrust_scale", "command_offset", "motor_tau",
                                  "rate_limit", "quantization_us", "dead_band_us", "esc_raw_min", "esc_raw_max",
                                  "pulse_min_us", "pulse_max_us")
TIMING_KEYS: tuple[str, ...] = ("command_delay", "measurement_delay")
SAFETY_KEYS: tuple[str, ...] = ("enabled", "horizon", "travel_margin", "angle_max", "rate_max", "action",
                                "brake_gain", "tilt_gain", "tilt_max", "level_kp", "level_kd")
#: Longest transport or measurement delay accepted, in sample periods ("several Ts").
MAX_DELAY_SAMPLES = 10
RATE_NAMES: tuple[str, ...] = ("xd", "yd", "thetad", "phid")
ANGLE_NAMES: tuple[str, ...] = ("theta", "phi")


@dataclass(frozen=True)
class Realism:
    """Every realism setting of a run; the defaults are the ideal rig of the thesis's simulations.

    Attributes:
        thrust_map: ``"ideal"`` (the command is the thrust), ``"eq18"`` (the thesis's fit) or the path
            of a thrust-stand CSV (resolved against the scenario file's folder).
        interpolation: ``"pchip"`` or ``"linear"`` for a CSV table.
        esc_command: The ESC's raw range and pulse widths.
        esc: Rate limit, pulse quantization, dead band and the plant's map error.
        motor_tau: First-order motor lag [s]; 0 = none.
        command_delay: Transport delay of the command [s]: the input changes this long after the sample.
        measurement_delay: The measurement at t_k is the output at t_k - this [s].
        encoders: Offset, scale error, absolute angle encoders.
        dropout: Probability per sample that a reading is lost (the last value held).
        dropout_outputs: Which outputs a loss affects (indices into [x, y, theta, phi]).
        safety: The supervisor.

    """

    thrust_map: str = "ideal"
    interpolation: str = "pchip"
    esc_command: EscCommand = field(default_factory=EscCommand)
    esc: EscChainSettings = field(default_factory=EscChainSettings)
    motor_tau: float = 0.0
    command_delay: float = 0.0
    measurement_delay: float = 0.0
    encoders: EncoderModel = field(default_factory=EncoderModel)
    dropout: float = 0.0
    dropout_outputs: tuple[int, ...] = (0, 1, 2, 3)
    safety: SupervisorSettings = field(default_factory=SupervisorSettings)

    @property
    def uses_esc_chain(self) -> bool:
        """True when the motors' commands go through an ESC model (a map, or any ESC setting)."""
        return self.thrust_map != "ideal" or self.esc != EscChainSettings()

    @property
    def is_default(self) -> bool:
        """True when nothing differs from the ideal rig (a plain :class:`~uavrig.rig.Rig` is then used)."""
        return (not self.uses_esc_chain and self.motor_tau == 0 and self.command_delay == 0
                and self.measurement_delay == 0 and not self.encoders.active and self.dropout == 0
                and not self.safety.enabled)

    def make_thrust_map(self) -> ThrustMap | None:
        """The thrust map object (None for ``"ideal"``)."""
        if self.thrust_map == "ideal":
            return None
        return _thrust_map(self.thrust_map, self.interpolation, self.esc_command)

    def replace(self, **changes: Any) -> Realism:
        """A copy with some fields changed."""
        return replace(self, **changes)


@lru_cache(maxsize=16)
def _thrust_map(spec: str, interpolation: str, esc: EscCommand) -> ThrustMap:
    if spec == "eq18":
        return eq18(esc)
    return TableThrustMap.from_csv(spec, interpolation=interpolation, esc=esc)  # type: ignore[arg-type]


DEFAULT_REALISM = Realism()


def _per_name(c: Checker, value: Any, path: str, names: tuple[str, ...], spec: Number,
              default: tuple[float, ...]) -> tuple[float, ...] | None:
    """Numbers by name: a mapping (missing names keep ``default``) or a list in the order of ``names``."""
    out = named_numbers(c, value, path, names, spec, default=default)
    return None if out is None else tuple(out)


def _declared(c: Checker, m: Mapping[str, Any], path: str, cls: type, *, names: Mapping[str, tuple[str, ...]] = {},
              specs: Mapping[str, Spec] = {}) -> dict[str, Any]:
    """The settings of ``cls`` that the mapping ``m`` gives, each checked by the spec its field declares
    (:func:`uavrig.validate.setting`; ``specs`` narrows one by what only the scenario knows). A list
    field in ``names`` is given by name or as a list; a refused value is left out (``c`` records it).
    """
    out = {}
    for f in dataclasses.fields(cls):
        if f.name not in m:
            continue
        spec = specs.get(f.name) or spec_of(f)
        where = join_path(path, f.name)
        if f.name in names:
            value = _per_name(c, m[f.name], where, names[f.name], spec.item, f.default)
        else:
            value = c.check(m[f.name], where, spec)
        if value is not None:
            out[f.name] = value
    return out


def parse(c: Checker, top: Mapping[str, Any], *, Ts: float | None, travel: float, hover_per_motor: float,
          source: str) -> Realism:
    """The realism settings of a scenario's top-level mapping; every problem is recorded on ``c``.

    Args:
        c: The scenario's checker (problems name the file and the key path).
        top: The scenario's top-level mapping.
        Ts: The scenario's sample period [s] (bounds the delays), None after a problem with it.
        travel: The travel half-range [m] (bounds the supervisor's margin).
        hover_per_motor: The thrust each motor needs to hover [N] (a thrust map must reach it).
        source: The scenario's file, against whose folder a thrust-table path is resolved.

    """
    rz = Realism()
    if "actuators" in top:
        rz = _parse_actuators(c, top["actuators"], rz, source=source, hover_per_motor=hover_per_motor)
    if "timing" in top:
        rz = _parse_timing(c, top["timing"], rz, Ts)
    if isinstance(top.get("sensors"), Mapping):
        rz = _parse_sensors(c, top["sensors"], rz)
    if "safety" in top:
        rz = _parse_safety(c, top["safety"], rz, travel)
    return rz


def _parse_actuators(c: Checker, value: Any, rz: Realism, *, source: str, hover_per_motor: float) -> Realism:
    p = "actuators"
    a = c.mapping(value, p, optional=ACTUATOR_KEYS)
    spec = c.get(a, "thrust_map", p, String(nonempty=True), default="ideal")
    interp = c.get(a, "interpolation", p, Choice(INTERPOLATIONS), default="pchip")
    d = EscCommand()
    raw_min = c.get(a, "esc_raw_min", p, Number(what="raw ESC command at normalized 0"), default=d.raw_min)
    raw_max = c.get(a, "esc_raw_max", p, Number(what="raw ESC command at normalized 1"), default=d.raw_max)
    pmin = c.get(a, "pulse_min_us", p, Number(lo=0.0, what="us"), default=d.pulse_min_us)
    pmax = c.get(a, "pulse_max_us", p, Number(lo=0.0, what="us"), default=d.pulse_max_us)
    esc_command = d
    if None not in (raw_min, raw_max, pmin, pmax):
        try:
            esc_command = EscCommand(raw_min, raw_max, pmin, pmax)
        except ThrustMapError as exc:
            c.fail(p, str(exc))
    chain = EscChainSettings(**_declared(c, a, p, EscChainSettings))
    tau = c.get(a, "motor_tau", p, Number(lo=0.0, hi=2.0, what="motor time constant, s, 0 = none"), default=0.0)
    if spec is not None and spec not in ("ideal", "eq18"):
        path = Path(spec).expanduser()
        if not path.is_absolute():
            base = Path(source).parent if source and not source.startswith("<") else Path()
            path = base / path
        if not str(path).endswith(".csv"):
            c.fail(join_path(p, "thrust_map"), f"expected 'ideal', 'eq18' or the path of a .csv thrust table, "
                                              f"got {describe(spec)}")
            spec = None
        else:
            spec = str(path.resolve())
    out = rz.replace(thrust_map=spec or "ideal", interpolation=interp or "pchip", esc_command=esc_command, esc=chain,
                     motor_tau=tau or 0.0)
    if spec is not None and interp is not None:
        try:
            m = out.make_thrust_map()
        except ThrustMapError as exc:
            c.fail(join_path(p, "thrust_map"), str(exc))
        else:
            peak = m.thrust_range[1] * chain.thrust_scale if m is not None else math.inf
            if not peak > hover_per_motor:
                c.fail(join_path(p, "thrust_map"), f"expected a map whose peak thrust (x thrust_scale) exceeds the "
                                                  f"hover thrust per motor, {hover_per_motor:.2f} N (else the rig "
                                                  f"cannot hover), got {peak:.2f} N")
    return out


def _parse_timing(c: Checker, value: Any, rz: Realism, Ts: float | None) -> Realism:
    p = "timing"
    t = c.mapping(value, p, optional=TIMING_KEYS)
    hi = MAX_DELAY_SAMPLES * Ts if Ts is not None else None
    what = f"s, at most {MAX_DELAY_SAMPLES} sample periods"
    cmd = c.get(t, "command_delay", p, Number(lo=0.0, hi=hi, what=what), default=0.0)
    meas = c.get(t, "measurement_delay", p, Number(lo=0.0, hi=hi, what=what), default=0.0)
    return rz.replace(command_delay=cmd or 0.0, measurement_delay=meas or 0.0)


def _parse_sensors(c: Checker, s: Mapping[str, Any], rz: Realism) -> Realism:
    p = "sensors"
    names = coords.OUTPUT_NAMES
    encoders = EncoderModel(**_declared(c, s, p, EncoderModel, names={"offset": names, "scale_error": names,
                                                                        "mount_angle": ANGLE_NAMES}))
    if "mount_angle" in s and not encoders.absolute_angles:
        c.fail(join_path(p, "mount_angle"), "only meaningful with absolute_angles: true")
    dropout = c.get(s, "dropout", p, Number(lo=0.0, hi=1.0, hi_open=True, what="probability per sample"),
                    default=0.0)
    outputs: tuple[int, ...] = (0, 1, 2, 3)
    if "dropout_outputs" in s:
        seq = c.sequence(s["dropout_outputs"], join_path(p, "dropout_outputs"), f"output names among {list(names)}")
        if seq is not None:
            bad = [v for v in seq if v not in names]
            if bad or not seq:
                c.fail(join_path(p, "dropout_outputs"), f"expected a non-empty list of names among {list(names)}, "
                                                        f"got {seq!r}")
            else:
                outputs = tuple(sorted({names.index(v) for v in seq}))
    return rz.replace(encoders=encoders, dropout=dropout or 0.0, dropout_outputs=outputs)


def _parse_safety(c: Checker, value: Any, rz: Realism, travel: float) -> Realism:
    p = "safety"
    s = c.mapping(value, p, optional=SAFETY_KEYS)
    before = len(c.errors)
    travel_margin = spec_of(SupervisorSettings.__dataclass_fields__["travel_margin"]).below(travel)
    given = _declared(c, s, p, SupervisorSettings, names={"rate_max": RATE_NAMES},
                      specs={"travel_margin": travel_margin})
    if len(c.errors) > before:
        return rz  # a problem was recorded
    settings = SupervisorSettings(**{"enabled": True, **given})  # a safety section switches it on
    return rz.replace(safety=settings)


__all__ = ["ACTUATOR_KEYS", "DEFAULT_REALISM", "SAFETY_KEYS", "SENSOR_KEYS", "TIMING_KEYS", "TOP_KEYS", "Realism",
           "parse"]
