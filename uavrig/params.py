"""Physical parameters of the rig, written once.

Both the MuJoCo plant (:mod:`uavrig.model.plant`) and the analytic model (:mod:`uavrig.model.equations`) are built
from one :class:`Params` object, so no parameter value is written twice. The defaults are the
thesis's Table 1, with its unit errors corrected (``c_theta`` and ``c_phi`` are rotational dampings in
N m s, see ``docs/model.md``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

from uavrig import validate

DampingConvention = Literal["relative", "absolute"]
DAMPING_CONVENTIONS: tuple[str, ...] = ("relative", "absolute")

#: The thesis's printed model errors, each a named term the analytic model can switch on
#: (``Params.errata``; :mod:`uavrig.model.equations`): name -> where it is printed and what it changes.
#: None of them is on by default; docs/model.md lists the correct forms, docs/thesis.md their effects.
MODEL_ERRATA: dict[str, str] = {
    "appA-G14": "Appendix A, G[1,4] = + l m1 phid sin(phi): the load's centrifugal term in the x equation with "
                "the wrong sign",
    "appA-Q3": "Appendix A, Q[3] = g sin(theta) (a2 m1 + a3 m2): the masses of the quadrotor's gravity moment swapped",
    "appA-Q4": "Appendix A, Q[4] = g l m2 sin(phi): the pendulum's gravity moment with the quadrotor's mass",
    "eq8-x": "eq. 8, x equation, -(a2 m2 - a3 m1) thetad^2 sin(theta): a minus inside the centrifugal coefficient",
    "eq8-y": "eq. 8, y equation, (a2 m2 a3 m1) thetad^2 cos(theta): a product for the sum a2 m2 + a3 m1",
    "eq7-kinetic": "eq. 7, kinetic energy without its 1/2 factors: mass matrix and centrifugal terms doubled",
    "sec2.3-forces": "sec. 2.3, generalized forces Q_nc = [0, T, M, 0]: the thrust always vertical, never tilted",
}
#: The model the thesis printed in Appendix A (and designed on): its three wrong terms.
APPENDIX_A_ERRATA: tuple[str, ...] = ("appA-G14", "appA-Q3", "appA-Q4")


class ParamsError(validate.ValidationError):
    """A parameter file or override is malformed; the message names the source, key and expectation.

    ``problems`` holds each problem on its own; the message is one line (the first, then the others).
    """


# What each parameter must be, declared once on its field (``validate.setting``). The upper limits are
# what a lab rig of this kind can physically be (docs/model.md, "Parameters and their limits"): far beyond
# every value the scenarios, sweeps and identification use, and well short of the values (a 1e9 m rope)
# that make MuJoCo's mass matrix singular.
MAX_MASS = 50.0  # [kg] each body
MAX_LENGTH = 5.0  # [m] lever arms and the rope
MAX_INERTIA = 100.0  # [kg m^2] about a body's own centre (50 kg spread over 5 m: m L^2 / 12 ~ 100)
MAX_LINEAR_DAMPING = 100.0  # [N s/m] (the rig's c_y is 0.3; the lab scenario's 1.0; sweeps clip at 2)
MAX_ROTARY_DAMPING = 10.0  # [N m s] (Table 1's 0.013)
MAX_G = 30.0  # [m/s^2] (any planet's surface but a gas giant's; Earth 9.81)
MAX_THRUST = 1000.0  # [N] per propeller (enough to lift three 50 kg bodies)
MAX_TRAVEL = 1000.0  # [m] the half-range of the end stops (the free-response checks use 1000 m: no stops)
#: [m] a trolley this far beyond its travel has broken through the end stops: the loop ends the run there.
FAR_TRAVEL = 0.5


def _positive(hi: float, unit: str) -> validate.Number:
    """A value in (0, hi] with its unit, worded for the messages ("a positive value <= 5 (m)")."""
    return validate.Number(0.0, hi, lo_open=True, expect=f"a positive value <= {hi:g} ({unit})",
                           type_expect="a number")


def _non_negative(hi: float, unit: str) -> validate.Number:
    """A value in [0, hi] with its unit ("a value >= 0 and <= 100 (N s/m)")."""
    return validate.Number(0.0, hi, expect=f"a value >= 0 and <= {hi:g} ({unit})", type_expect="a number")


@dataclass(frozen=True, kw_only=True)
class Params:
    """Parameters of the planar UAV rig (thesis Table 1 and the actuator data).

    Attributes:
        m1: Load mass [kg].
        m2: Quadrotor mass [kg].
        m3: Trolley mass [kg] (moves in x and y).
        m4: Vertical guide mass [kg] (moves in x only).
        a1: Distance from the quadrotor centre to each propeller's thrust line [m].
        a2: Distance from the quadrotor hinge down to the quadrotor's centre of mass [m].
        a3: Distance from the quadrotor hinge down to the pendulum hinge, on the body axis [m].
        l: Rope length, pendulum hinge to the load's centre of mass [m].
        I_S1: Load's moment of inertia about its own centre of mass [kg m^2].
        I_S2: Quadrotor's moment of inertia about its centre of mass [kg m^2].
        c_x: Viscous damping of the horizontal rail [kg/s = N s/m].
        c_y: Viscous damping of the vertical guide [kg/s = N s/m].
        c_theta: Rotational damping of the quadrotor hinge [N m s].
        c_phi: Rotational damping of the pendulum hinge [N m s].
        g: Gravitational acceleration [m/s^2].
        thrust_max: Largest thrust of one propeller [N] (1.8 kgf measured on the rig).
        travel: Half-range of the x and y travel from the start position [m].
        phi_damping: Which rate ``c_phi`` acts on: ``"relative"`` (phid - thetad, a bearing on the
            quadrotor, the default) or ``"absolute"`` (phid, the thesis's Rayleigh function eq. 5).
        errata: Printed model errors of the thesis switched on in the analytic model (names of
            :data:`MODEL_ERRATA`; empty, the correct model, by default). The MuJoCo plant cannot
            represent them: a run with errata needs the analytic plant (scenario key ``plant``).

    """

    m1: float = validate.setting(0.3, _positive(MAX_MASS, "kg"))
    m2: float = validate.setting(0.72, _positive(MAX_MASS, "kg"))
    m3: float = validate.setting(1.0, _positive(MAX_MASS, "kg"))
    m4: float = validate.setting(0.4, _positive(MAX_MASS, "kg"))
    a1: float = validate.setting(0.225, _positive(MAX_LENGTH, "m"))
    a2: float = validate.setting(0.07, _non_negative(MAX_LENGTH, "m"))
    a3: float = validate.setting(0.066, _non_negative(MAX_LENGTH, "m"))
    l: float = validate.setting(0.7, _positive(MAX_LENGTH, "m"))  # noqa: E741 - the thesis's symbol for the rope length
    I_S1: float = validate.setting(0.061, _positive(MAX_INERTIA, "kg m^2"))
    I_S2: float = validate.setting(0.02, _positive(MAX_INERTIA, "kg m^2"))
    c_x: float = validate.setting(0.04, _non_negative(MAX_LINEAR_DAMPING, "N s/m"))
    c_y: float = validate.setting(0.3, _non_negative(MAX_LINEAR_DAMPING, "N s/m"))
    c_theta: float = validate.setting(0.013, _non_negative(MAX_ROTARY_DAMPING, "N m s"))
    c_phi: float = validate.setting(0.013, _non_negative(MAX_ROTARY_DAMPING, "N m s"))
    g: float = validate.setting(9.81, _positive(MAX_G, "m/s^2"))
    thrust_max: float = validate.setting(1.8 * 9.80665, _positive(MAX_THRUST, "N"))
    travel: float = validate.setting(1.0, _positive(MAX_TRAVEL, "m"))
    phi_damping: DampingConvention = validate.setting("relative", validate.Choice(DAMPING_CONVENTIONS))
    errata: tuple[str, ...] = validate.setting((), validate.ListOf(validate.Choice(MODEL_ERRATA),
                                                                   what="names of thesis errata"))

    def __post_init__(self) -> None:
        errors = validate_values({f.name: getattr(self, f.name) for f in fields(self)})
        if errors:
            raise ParamsError([f"invalid parameters: {errors[0]}", *errors[1:]])
        # One canonical form (a tuple in MODEL_ERRATA's order, each name once): equal sets compare and hash equal.
        object.__setattr__(self, "errata", tuple(n for n in MODEL_ERRATA if n in self.errata))

    # Derived quantities used by both models (kept as properties so they are never stored twice).
    @property
    def m123(self) -> float:
        """Mass carried by the vertical slide, m1 + m2 + m3 [kg]."""
        return self.m1 + self.m2 + self.m3

    @property
    def hover_thrust(self) -> float:
        """Total thrust that holds the rig at rest, (m1 + m2 + m3) g [N]."""
        return self.m123 * self.g

    @property
    def u_hover(self) -> tuple[float, float]:
        """Hover input u_e = [T, M] = [(m1 + m2 + m3) g, 0]."""
        return (self.hover_thrust, 0.0)

    def replace(self, **changes: Any) -> Params:
        """Return a copy with some values changed (validated like the constructor)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ParamsError(f"unknown parameter(s) {unknown}; known: {param_names()}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All values as a plain dict (YAML/JSON friendly)."""
        return dataclasses.asdict(self)

    def changes(self) -> dict[str, Any]:
        """The values that differ from Table 1's (the overrides that give these parameters)."""
        default = Params()
        return {k: v for k, v in self.to_dict().items() if v != getattr(default, k)}

    @classmethod
    def from_yaml(cls, path: str | Path, *, base: Params | None = None) -> Params:
        """Load parameters from a YAML mapping; keys not given keep the value of ``base``.

        Raises:
            ParamsError: naming the file, the key and what was expected.

        """
        path = Path(path)
        data = validate.read_yaml(path, what="parameter", error=ParamsError)
        if data is None:
            data = {}
        return (base or cls()).with_overrides(data, source=str(path))

    def with_overrides(self, data: Any, *, source: str = "overrides") -> Params:
        """Return a copy with the values of a mapping applied, checked key by key.

        Args:
            data: Mapping of parameter name to value.
            source: Where the mapping came from (a file name or key path), used in messages.

        """
        if not isinstance(data, Mapping):
            raise ParamsError(f"{source}: expected a mapping of parameter names to values, got "
                             f"{validate.describe(data)}")
        errors = []
        values: dict[str, Any] = {}
        known = {f.name: f for f in fields(self)}
        for key, value in data.items():
            if key not in known:
                errors.append(f"{source}: unknown key '{key}' (known: {', '.join(known)})")
                continue
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            values[key] = float(value) if number and key not in ("phi_damping", "errata") else value  # checked below
        errors += [f"{source}: {e}" for e in validate_values({**self.to_dict(), **values}, only=values)]
        if errors:
            raise ParamsError(errors)
        return dataclasses.replace(self, **values)


#: The parameter set the thesis designed its controllers on, identified from its Appendix B (docs/thesis.md):
#: Table 1 with m1 = 0.2 kg and I_S1 = m1 l^2 = 0.098 kg m^2 (the thesis's own rule for I_S1, added to the
#: m1 l^2 of the mass matrix: the load's inertia counted twice), the damping on the absolute pendulum rate.
#: The model errors of Appendix A are not part of it: ``thesis_params`` adds them.
PARAMETER_SETS: dict[str, dict[str, Any]] = {
    "thesis-design": {"m1": 0.2, "I_S1": 0.098, "phi_damping": "absolute"},
}


def parameter_set(name: str, *, errata: tuple[str, ...] = ()) -> Params:
    """The named parameter set (:data:`PARAMETER_SETS`) as Params, with ``errata`` switched on.

    Raises:
        ParamsError: for an unknown name.

    """
    if name not in PARAMETER_SETS:
        raise ParamsError(f"unknown parameter set '{name}' (known: {', '.join(PARAMETER_SETS)})")
    return Params().replace(**PARAMETER_SETS[name], errata=tuple(errata))


def thesis_params() -> Params:
    """The thesis's design model: the ``thesis-design`` set with the Appendix A errata (its Appendix B, exactly)."""
    return parameter_set("thesis-design", errata=APPENDIX_A_ERRATA)


def hover_problem(p: Params) -> str:
    """'' when the motors can hold the rig at hover, else what is wrong (one rule for scenarios and commands).

    Each of the two propellers must give more than half the hover thrust, (m1 + m2 + m3) g / 2;
    otherwise no controller can hold the rig up and every result would be a clipped-motor artefact.
    """
    hover = 0.5 * p.hover_thrust
    if p.thrust_max > hover:
        return ""
    return (f"expected more than the hover thrust per motor, (m1 + m2 + m3) g / 2 = {hover:.2f} N "
            f"(else the rig cannot hover), got {p.thrust_max:g}")


def param_names() -> list[str]:
    """Names of all parameters, in declaration order."""
    return [f.name for f in fields(Params)]


def validate_values(values: Mapping[str, Any], *, only: Mapping[str, Any] | None = None) -> list[str]:
    """Check physical plausibility; return one message per bad key (empty when all is well)."""
    c = validate.Checker(where="key '{path}' ")
    specs = {f.name: validate.spec_of(f) for f in fields(Params)}
    check = values if only is None else {k: values[k] for k in only}
    for key, value in check.items():
        c.check(value, key, specs.get(key) or validate.Number(type_expect="a number"))
    return c.errors


def limits(name: str) -> tuple[float, float]:
    """The accepted range ``(lo, hi)`` of a numeric parameter (a closed or open end as its spec says)."""
    spec = {f.name: validate.spec_of(f) for f in fields(Params)}.get(name)
    if not isinstance(spec, validate.Number):
        raise ParamsError(f"'{name}' is not a numeric parameter (known: {', '.join(param_names())})")
    return (float("-inf") if spec.lo is None else spec.lo, float("inf") if spec.hi is None else spec.hi)
