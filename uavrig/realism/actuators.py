"""Propeller thrust maps: the ESC command of one motor -> its static thrust, and back.

A thrust map answers two questions for one motor + ESC + propeller:

* ``thrust(c)``: the static thrust [N] that the raw ESC command ``c`` gives (what a thrust stand measures);
* ``command(T)``: the raw command that gives thrust ``T`` [N] (the inverse, clipped to the map's range).

Two maps are provided, both strictly increasing on their command range (so the inverse is unique):

* :class:`QuadraticThrustMap`: ``T = a c^2 + b c + d`` in kgf (or N), the form of the thesis's fit eq. 18,
  ``T[kgf] = -9.876e-5 c^2 + 0.02879 c - 0.8069`` (:data:`EQ18`), with ``c`` the value the thesis sent to
  the BeagleBone Blue's Servo Motor block. The command range is the rising part of the parabola where
  the thrust is not negative: from the smaller root (about c = 31.4) to the vertex (about c = 145.8,
  1.29 kgf = 12.66 N). Below the range the motor gives no thrust; above it the map holds the peak (the
  fit is not trusted past its vertex, where the parabola would fall again).
* :class:`TableThrustMap`: a measured table (command, thrust), e.g. from a thrust-stand CSV
  (:meth:`TableThrustMap.from_csv`), interpolated monotonically (PCHIP, which never overshoots between
  points, or piecewise linear); the inverse is the exact inverse of the same interpolant.

Commands are raw values as the ESC driver takes them. :class:`EscCommand` converts between raw values,
the normalized command 0..1 and the PWM pulse width [us]. Its defaults are the Servo Motor block of
Simulink's BeagleBone Blue support package (input 0..180, the "shaft angle") with the usual hobby-servo
pulse of 1000..2000 us for 0..180 (an assumption: the block's documentation gives the input range, not
the pulse widths), so one microsecond of pulse width is 0.18 raw units.

All thrusts in this module's API are in newtons; kgf appear only in coefficients and files that say so.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from uavrig.errors import InputError
from uavrig.validate import Number, check_fields, setting

#: One kilogram-force [N] (standard gravity), the unit of the thesis's thrust measurements.
KGF = 9.80665

ThrustUnit = Literal["N", "kgf", "g"]
_UNIT_TO_N: dict[str, float] = {"N": 1.0, "kgf": KGF, "g": KGF / 1000.0}


class ThrustMapError(InputError, ValueError):
    """A thrust map cannot be built from the given values or file; the message says which value and why."""


@dataclass(frozen=True)
class EscCommand:
    """How the ESC command is written: raw range, and the PWM pulse widths at its ends.

    Attributes:
        raw_min: Raw command at the bottom of the range (normalized 0).
        raw_max: Raw command at the top of the range (normalized 1).
        pulse_min_us: PWM pulse width at ``raw_min`` [us].
        pulse_max_us: PWM pulse width at ``raw_max`` [us].

    """

    raw_min: float = 0.0
    raw_max: float = 180.0
    pulse_min_us: float = 1000.0
    pulse_max_us: float = 2000.0

    def __post_init__(self) -> None:
        for name in ("raw_min", "raw_max", "pulse_min_us", "pulse_max_us"):
            if not math.isfinite(getattr(self, name)):
                raise ThrustMapError(f"ESC command: {name} must be a finite number, got {getattr(self, name)!r}")
        if not self.raw_max > self.raw_min:
            raise ThrustMapError(f"ESC command: raw_max ({self.raw_max:g}) must exceed raw_min ({self.raw_min:g})")
        if not self.pulse_max_us > self.pulse_min_us:
            raise ThrustMapError(f"ESC command: pulse_max_us ({self.pulse_max_us:g}) must exceed "
                                 f"pulse_min_us ({self.pulse_min_us:g})")

    @property
    def raw_per_us(self) -> float:
        """Raw command units per microsecond of pulse width (0.18 for 0..180 over 1000..2000 us)."""
        return (self.raw_max - self.raw_min) / (self.pulse_max_us - self.pulse_min_us)

    def normalized(self, raw: ArrayLike) -> np.ndarray:
        """Normalized command (0 at ``raw_min``, 1 at ``raw_max``; not clipped) from raw command(s)."""
        return (np.asarray(raw, dtype=float) - self.raw_min) / (self.raw_max - self.raw_min)

    def raw(self, normalized: ArrayLike) -> np.ndarray:
        """Raw command(s) from normalized command(s) (not clipped)."""
        return self.raw_min + np.asarray(normalized, dtype=float) * (self.raw_max - self.raw_min)

    def pulse_us(self, raw: ArrayLike) -> np.ndarray:
        """PWM pulse width(s) [us] of raw command(s)."""
        return self.pulse_min_us + (np.asarray(raw, dtype=float) - self.raw_min) / self.raw_per_us

    def raw_from_pulse(self, pulse_us: ArrayLike) -> np.ndarray:
        """Raw command(s) of PWM pulse width(s) [us]."""
        return self.raw_min + (np.asarray(pulse_us, dtype=float) - self.pulse_min_us) * self.raw_per_us

    def quantize(self, raw: ArrayLike, step_us: float = 1.0) -> np.ndarray:
        """Raw command(s) rounded to whole steps of ``step_us`` microseconds of pulse width."""
        if not step_us > 0:
            raise ValueError(f"step_us must be positive, got {step_us!r}")
        p = self.pulse_us(raw)
        return self.raw_from_pulse(self.pulse_min_us + np.round((p - self.pulse_min_us) / step_us) * step_us)


@runtime_checkable
class ThrustMap(Protocol):
    """A strictly increasing map from the raw ESC command to one motor's static thrust [N]."""

    esc: EscCommand

    @property
    def command_range(self) -> tuple[float, float]:
        """(lowest, highest) raw command on which the map rises; commands outside are clipped to it."""
        ...

    @property
    def thrust_range(self) -> tuple[float, float]:
        """(thrust at the lowest command, thrust at the highest command) [N]."""
        ...

    def thrust(self, command: ArrayLike) -> np.ndarray:
        """Static thrust [N] of raw command(s), the command clipped to :attr:`command_range` first."""
        ...

    def command(self, thrust: ArrayLike) -> np.ndarray:
        """The raw commands giving these thrusts [N], each thrust clipped to :attr:`thrust_range` first."""
        ...


class _MapBase:
    """What both maps share: the normalized-command forms and the peak thrust."""

    esc: EscCommand

    @property
    def command_range(self) -> tuple[float, float]:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def thrust_range(self) -> tuple[float, float]:  # pragma: no cover - overridden
        raise NotImplementedError

    def thrust(self, command: ArrayLike) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def command(self, thrust: ArrayLike) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def peak_thrust(self) -> float:
        """The largest thrust the map gives [N] (the motor's thrust limit)."""
        return self.thrust_range[1]

    def thrust_normalized(self, normalized: ArrayLike) -> np.ndarray:
        """Static thrust [N] of normalized command(s) 0..1 (see :class:`EscCommand`)."""
        return self.thrust(self.esc.raw(normalized))

    def command_normalized(self, thrust: ArrayLike) -> np.ndarray:
        """Normalized command(s) giving thrust(s) [N] (clipped to the map's range)."""
        return self.esc.normalized(self.command(thrust))


class QuadraticThrustMap(_MapBase):
    """T = a c^2 + b c + d on the rising, non-negative part of the parabola (the thesis's eq. 18 form).

    Args:
        a, b, d: Coefficients, thrust in ``unit`` per raw command unit (squared for ``a``).
        unit: Unit of the coefficients' thrust: ``"kgf"`` (the thesis's), ``"N"`` or ``"g"``.
        command_range: (lowest, highest) raw command to use; by default the widest range on which the
            parabola rises with a thrust >= 0, within the ESC's raw range. A given range must lie inside
            that one.
        esc: The ESC command convention (raw range, pulse widths).

    Raises:
        ThrustMapError: non-finite coefficients, a parabola that does not rise with positive thrust
            anywhere in the ESC range, or a ``command_range`` outside the rising part.

    """

    def __init__(
        self,
        a: float,
        b: float,
        d: float,
        *,
        unit: ThrustUnit = "kgf",
        command_range: tuple[float, float] | None = None,
        esc: EscCommand | None = None,
    ) -> None:
        if unit not in _UNIT_TO_N:
            raise ThrustMapError(f"quadratic thrust map: unit must be one of {sorted(_UNIT_TO_N)}, got {unit!r}")
        for name, v in (("a", a), ("b", b), ("d", d)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ThrustMapError(f"quadratic thrust map: coefficient {name} must be a finite number, got {v!r}")
        self.esc = esc or EscCommand()
        self.unit = unit
        self.coefficients = (float(a), float(b), float(d))
        s = _UNIT_TO_N[unit]
        self._a, self._b, self._d = a * s, b * s, d * s  # in N
        lo, hi = self._rising_range()
        if command_range is not None:
            c0, c1 = (float(v) for v in command_range)
            if not (math.isfinite(c0) and math.isfinite(c1) and c1 > c0):
                raise ThrustMapError(f"quadratic thrust map: command_range must be two finite numbers, low < high, "
                                     f"got {command_range!r}")
            tol = 1e-9 * max(1.0, abs(hi))
            if c0 < lo - tol or c1 > hi + tol:
                raise ThrustMapError(f"quadratic thrust map: command_range [{c0:g}, {c1:g}] leaves the part where "
                                     f"the thrust rises and is >= 0, [{lo:.6g}, {hi:.6g}]")
            lo, hi = max(c0, lo), min(c1, hi)
        self._lo, self._hi = lo, hi
        self._t_lo, self._t_hi = float(self._poly(lo)), float(self._poly(hi))

    def _poly(self, c: np.ndarray | float) -> np.ndarray:
        return (self._a * c + self._b) * c + self._d

    def _rising_range(self) -> tuple[float, float]:
        """Widest [lo, hi] within the ESC range where T' > 0 and T >= 0."""
        a, b = self._a, self._b
        lo, hi = self.esc.raw_min, self.esc.raw_max
        if a != 0.0:  # the derivative 2 a c + b is positive on one side of the vertex
            vertex = -b / (2.0 * a)
            lo, hi = (lo, min(hi, vertex)) if a < 0 else (max(lo, vertex), hi)
        elif b <= 0.0:
            lo, hi = hi, lo  # constant or falling: no rising part
        if hi > lo and self._poly(lo) < 0.0:  # start where the thrust becomes >= 0 (the rising branch's root)
            if self._poly(hi) <= 0.0:
                lo = hi
            else:
                lo = max(lo, float(self._root(0.0)))
        if not hi > lo:
            raise ThrustMapError(
                f"quadratic thrust map T = {self.coefficients[0]:g} c^2 + {self.coefficients[1]:g} c + "
                f"{self.coefficients[2]:g} [{self.unit}] does not rise with a positive thrust anywhere in the ESC "
                f"range [{self.esc.raw_min:g}, {self.esc.raw_max:g}]")
        return float(lo), float(hi)

    def _root(self, thrust: np.ndarray | float) -> np.ndarray:
        """The command on the rising branch where the parabola equals ``thrust`` [N] (quadratic formula).

        c = (-b + sqrt(b^2 - 4 a (d - T))) / (2 a), written as 2 (T - d) / (b + sqrt(...)) so that it holds
        for a = 0 and loses no digits when a is small (the branch with 2 a c + b = +sqrt(...) > 0).
        """
        a, b, d = self._a, self._b, self._d
        disc = np.maximum(b * b - 4.0 * a * (d - np.asarray(thrust, dtype=float)), 0.0)
        return 2.0 * (np.asarray(thrust, dtype=float) - d) / (b + np.sqrt(disc))

    @property
    def command_range(self) -> tuple[float, float]:
        """(lowest, highest) raw command of the rising part used (for eq. 18 about 31.41 .. 145.76)."""
        return self._lo, self._hi

    @property
    def thrust_range(self) -> tuple[float, float]:
        """(thrust at the lowest command, the peak thrust) [N] (eq. 18: 0 .. 12.66 N)."""
        return self._t_lo, self._t_hi

    @property
    def vertex(self) -> tuple[float, float] | None:
        """(command, thrust [N]) of the parabola's vertex, or None for a straight line."""
        if self._a == 0.0:
            return None
        c = -self._b / (2.0 * self._a)
        return float(c), float(self._poly(c))

    def thrust(self, command: ArrayLike) -> np.ndarray:
        """Static thrust [N] of raw command(s) (clipped to :attr:`command_range`: 0 below, the peak above)."""
        return self._poly(np.clip(np.asarray(command, dtype=float), self._lo, self._hi))

    def command(self, thrust: ArrayLike) -> np.ndarray:
        """The raw commands for these thrusts [N], clipped to :attr:`thrust_range` first (the rising root)."""
        t = np.clip(np.asarray(thrust, dtype=float), self._t_lo, self._t_hi)
        return np.clip(self._root(t), self._lo, self._hi)

    def __repr__(self) -> str:
        a, b, d = self.coefficients
        return f"QuadraticThrustMap(a={a!r}, b={b!r}, d={d!r}, unit={self.unit!r}, command_range={self.command_range})"


#: The thesis's eq. 18 thrust fit (one KAVAN C3542-1250 motor, R-60SB ESC, 10x5 propeller), kgf per raw command.
EQ18_COEFFICIENTS: tuple[float, float, float] = (-9.876e-5, 0.02879, -0.8069)


def eq18(esc: EscCommand | None = None) -> QuadraticThrustMap:
    """The thesis's eq. 18 map: T[kgf] = -9.876e-5 c^2 + 0.02879 c - 0.8069 (c 31.41..145.76 -> 0..12.66 N)."""
    return QuadraticThrustMap(*EQ18_COEFFICIENTS, unit="kgf", esc=esc)


Interpolation = Literal["pchip", "linear"]
INTERPOLATIONS: tuple[str, ...] = ("pchip", "linear")


class TableThrustMap(_MapBase):
    """A measured thrust table, interpolated monotonically, with the exact inverse of that interpolant.

    Args:
        commands: Raw commands (N,), strictly increasing, N >= 2.
        thrusts: Thrusts (N,) in ``unit``, strictly increasing (a map must rise for its inverse to exist).
        unit: ``"N"``, ``"kgf"`` or ``"g"``.
        interpolation: ``"pchip"`` (monotone cubic, scipy's PchipInterpolator: no overshoot between points,
            smooth) or ``"linear"``.
        esc: The ESC command convention.
        source: Where the table came from (a file name), used in messages.

    The command range is the table's first to last command; commands outside it are clipped to it (the
    map is not extrapolated), so the thrust range is the first to last measured thrust.

    """

    def __init__(
        self,
        commands: Sequence[float] | np.ndarray,
        thrusts: Sequence[float] | np.ndarray,
        *,
        unit: ThrustUnit = "N",
        interpolation: Interpolation = "pchip",
        esc: EscCommand | None = None,
        source: str = "thrust table",
    ) -> None:
        if unit not in _UNIT_TO_N:
            raise ThrustMapError(f"{source}: unit must be one of {sorted(_UNIT_TO_N)}, got {unit!r}")
        if interpolation not in INTERPOLATIONS:
            raise ThrustMapError(f"{source}: interpolation must be one of {list(INTERPOLATIONS)}, "
                                 f"got {interpolation!r}")
        c = np.asarray(commands, dtype=float).ravel()
        t = np.asarray(thrusts, dtype=float).ravel() * _UNIT_TO_N[unit]
        if c.size != t.size:
            raise ThrustMapError(f"{source}: {c.size} commands but {t.size} thrusts")
        if c.size < 2:
            raise ThrustMapError(f"{source}: at least 2 (command, thrust) points are needed, got {c.size}")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(t))):
            raise ThrustMapError(f"{source}: commands and thrusts must be finite numbers")
        for what, v in (("commands", c), ("thrusts", t)):
            bad = np.nonzero(np.diff(v) <= 0)[0]
            if bad.size:
                i = int(bad[0])
                raise ThrustMapError(f"{source}: {what} must be strictly increasing (point {i + 1}: {v[i]:g}, "
                                     f"point {i + 2}: {v[i + 1]:g}); a thrust map must rise to have an inverse")
        if t[0] < 0:
            raise ThrustMapError(f"{source}: thrusts must be >= 0, got {t[0]:g} N at command {c[0]:g}")
        self.esc = esc or EscCommand()
        self.unit = unit
        self.interpolation = interpolation
        self.source = source
        self.commands = c
        self.thrusts = t  # in N
        if interpolation == "pchip":
            from scipy.interpolate import PchipInterpolator

            self._pp = PchipInterpolator(c, t, extrapolate=False)
            self._coef = np.asarray(self._pp.c)  # (4, N-1): highest power first, in (c - c_i)
        else:
            self._pp = None
            self._coef = np.empty((0, 0))

    @classmethod
    def from_csv(
        cls,
        path: str | Path,
        *,
        interpolation: Interpolation = "pchip",
        esc: EscCommand | None = None,
    ) -> TableThrustMap:
        """A table from a thrust-stand CSV file.

        The file has a header row naming a ``command`` column (raw ESC command) and one thrust column,
        ``thrust_N``, ``thrust_kgf`` or ``thrust_g`` (the unit is in the name); other columns are ignored,
        lines starting with ``#`` are comments. Rows are sorted by command. Repeated measurements of one
        command are averaged.

        Raises:
            ThrustMapError: unreadable file, missing columns, a value that is not a number (with its
                line), or a table that does not rise.

        """
        path = Path(path)
        src = str(path)
        try:
            lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        except OSError as exc:
            raise ThrustMapError(f"{src}: cannot read thrust table ({exc.strerror})") from exc
        if not lines:
            raise ThrustMapError(f"{src}: no header row (expected columns command and thrust_N/thrust_kgf/thrust_g)")
        rows = list(csv.reader(lines))
        header = [h.strip() for h in rows[0]]
        units = [u for u in ("N", "kgf", "g") if f"thrust_{u}" in header]
        if "command" not in header or len(units) != 1:
            raise ThrustMapError(f"{src}: header {header} must name a 'command' column and exactly one of "
                                 "thrust_N, thrust_kgf, thrust_g")
        ic, it = header.index("command"), header.index(f"thrust_{units[0]}")
        data: dict[float, list[float]] = {}
        for n, row in enumerate(rows[1:], start=2):
            try:
                cmd, thr = float(row[ic]), float(row[it])
            except (ValueError, IndexError) as exc:
                raise ThrustMapError(f"{src}: data row {n}: expected numbers in columns command and "
                                     f"thrust_{units[0]}, got {row}") from exc
            data.setdefault(cmd, []).append(thr)
        cmds = sorted(data)
        return cls(cmds, [float(np.mean(data[k])) for k in cmds], unit=units[0],  # type: ignore[arg-type]
                   interpolation=interpolation, esc=esc, source=src)

    @property
    def command_range(self) -> tuple[float, float]:
        """(first, last) command of the table."""
        return float(self.commands[0]), float(self.commands[-1])

    @property
    def thrust_range(self) -> tuple[float, float]:
        """(first, last) thrust of the table [N]."""
        return float(self.thrusts[0]), float(self.thrusts[-1])

    def thrust(self, command: ArrayLike) -> np.ndarray:
        """Static thrust [N] of raw command(s), clipped to the table's command range (no extrapolation)."""
        c = np.clip(np.asarray(command, dtype=float), self.commands[0], self.commands[-1])
        if self._pp is None:
            return np.interp(c, self.commands, self.thrusts)
        return np.asarray(self._pp(c), dtype=float)

    def command(self, thrust: ArrayLike) -> np.ndarray:
        """The raw commands for these thrusts [N] (clipped to the thrust range): the interpolant's inverse."""
        t = np.clip(np.asarray(thrust, dtype=float), self.thrusts[0], self.thrusts[-1])
        if self._pp is None:
            return np.interp(t, self.thrusts, self.commands)
        return self._invert_pchip(t)

    def _invert_pchip(self, t: np.ndarray) -> np.ndarray:
        """Solve p_i(c) = t on the segment whose end thrusts bracket t (bisection-safeguarded Newton).

        A PCHIP segment between rising points is monotone, so the root is unique; 60 iterations of the
        safeguard halve the bracket far below double precision.
        """
        shape = t.shape
        tt = t.ravel()
        i = np.clip(np.searchsorted(self.thrusts, tt, side="right") - 1, 0, self.commands.size - 2)
        c0, c1 = self.commands[i], self.commands[i + 1]
        k3, k2, k1, k0 = (self._coef[j, i] for j in range(4))
        lo, hi = np.zeros_like(tt), c1 - c0
        s = (tt - self.thrusts[i]) / (self.thrusts[i + 1] - self.thrusts[i]) * hi  # linear first guess
        for _ in range(60):
            f = ((k3 * s + k2) * s + k1) * s + k0 - tt
            lo = np.where(f < 0, s, lo)
            hi = np.where(f > 0, s, hi)
            df = (3 * k3 * s + 2 * k2) * s + k1
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = s - f / df
            inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
            s_new = np.where(inside, newton, 0.5 * (lo + hi))
            if np.all(np.abs(s_new - s) <= 1e-15 * np.maximum(1.0, np.abs(c0))):
                s = s_new
                break
            s = s_new
        return (c0 + s).reshape(shape)

    def __repr__(self) -> str:
        return (f"TableThrustMap({self.commands.size} points, command_range={self.command_range}, "
                f"interpolation={self.interpolation!r}, source={self.source!r})")



class LinearThrustMap(_MapBase):
    """T = thrust_max * normalized command: the ideal motor, whose command is its thrust.

    Used where no measured map is given but the ESC's command steps (rate limit, pulse quantization,
    dead band) are still to be modelled: 0..thrust_max over the ESC's raw range.
    """

    def __init__(self, thrust_max: float, *, esc: EscCommand | None = None) -> None:
        if not (math.isfinite(thrust_max) and thrust_max > 0):
            raise ThrustMapError(f"linear thrust map: thrust_max must be a positive number, got {thrust_max!r}")
        self.esc = esc or EscCommand()
        self.thrust_max = float(thrust_max)

    @property
    def command_range(self) -> tuple[float, float]:
        """The ESC's whole raw range."""
        return self.esc.raw_min, self.esc.raw_max

    @property
    def thrust_range(self) -> tuple[float, float]:
        """(0, thrust_max) [N]."""
        return 0.0, self.thrust_max

    def thrust(self, command: ArrayLike) -> np.ndarray:
        """thrust_max times the normalized command, clipped to 0..1."""
        return self.thrust_max * np.clip(self.esc.normalized(command), 0.0, 1.0)

    def command(self, thrust: ArrayLike) -> np.ndarray:
        """The raw commands for these thrusts [N] (clipped to 0..thrust_max)."""
        return self.esc.raw(np.clip(np.asarray(thrust, dtype=float), 0.0, self.thrust_max) / self.thrust_max)


@dataclass(frozen=True)
class EscChainSettings:
    """What happens to one motor's thrust demand on its way to the propeller, sample by sample.

    Attributes:
        rate_limit: Largest change of the normalized ESC command per second [1/s] (1/s: the whole
            range in one second); 0 = no limit.
        quantization_us: The PWM pulse width's step [us] (1 on a timer counting microseconds); 0 = none.
        dead_band_us: The ESC ignores a new command closer than this to the one it holds [us] (a
            servo's dead-band width); 0 = none.
        thrust_scale: The plant's motors give this times what the map says (battery sag, another
            propeller: a map error the controller does not know); 1 = the map is right.
        command_offset: The plant's map is shifted by this many raw units (its zero-thrust point is
            higher by this much: another ESC calibration); 0 = the map is right.

    """

    rate_limit: float = setting(0.0, Number(lo=0.0, what="normalized command per second, 0 = none"))
    quantization_us: float = setting(0.0, Number(lo=0.0, hi=100.0, what="PWM step in us, 0 = none"))
    dead_band_us: float = setting(0.0, Number(lo=0.0, hi=100.0, what="us, 0 = none"))
    thrust_scale: float = setting(1.0, Number(lo=0.1, hi=10.0, what="the plant's thrust / the map's"))
    command_offset: float = setting(0.0, Number(lo=-1000.0, hi=1000.0, what="raw command units"))

    def __post_init__(self) -> None:
        check_fields(self, owner="actuators")


class EscChain:
    """One sample's way from the two motors' thrust demands [N] to their static thrusts [N].

    demand -> ESC command by the believed map's inverse (clipped to its range: counted) -> rate
    limit -> dead band -> pulse quantization -> the plant's map (believed map, shifted by
    ``command_offset``, times ``thrust_scale``) -> static thrust. A first-order motor lag from the
    static thrust to the propeller's thrust is the plant's (MuJoCo's actuator dynamics).

    Args:
        thrust_map: The map the controller believes (its inverse turns demands into commands).
        settings: Rate limit, quantization, dead band and the plant's map error.
        Ts: The controller's sample period [s] (the rate limit's step).

    """

    def __init__(self, thrust_map: ThrustMap, settings: EscChainSettings, Ts: float) -> None:
        self.map = thrust_map
        self.settings = settings
        self.Ts = float(Ts)
        esc = thrust_map.esc
        self._span = esc.raw_max - esc.raw_min
        self._max_step = settings.rate_limit * self.Ts * self._span if settings.rate_limit > 0 else math.inf
        self._dead = settings.dead_band_us * esc.raw_per_us
        self.clips = 0
        self.reset(np.zeros(2))

    def reset(self, thrusts: ArrayLike) -> None:
        """Start holding the commands that give these static thrusts (2,) [N]; clip count zeroed."""
        self.command_held = np.asarray(self.map.command(np.asarray(thrusts, dtype=float)), dtype=float).copy()
        self.clips = 0

    def plant_thrust(self, command: ArrayLike) -> np.ndarray:
        """The plant's static thrust [N] of raw command(s): the believed map with the map error applied."""
        s = self.settings
        return s.thrust_scale * self.map.thrust(np.asarray(command, dtype=float) - s.command_offset)

    def step(self, demand: ArrayLike) -> np.ndarray:
        """The ESC commands for this sample's thrust demands (2,) [N]; returns the plant's static thrusts (2,).

        The raw commands sent are :attr:`command_held` afterwards. A demand outside the believed map's
        thrust range is clipped and counted in :attr:`clips` (once per sample).
        """
        s, m = self.settings, self.map
        d = np.asarray(demand, dtype=float)
        lo, hi = m.thrust_range
        if np.any((d < lo - 1e-9) | (d > hi + 1e-9)):
            self.clips += 1
        c = np.asarray(m.command(d), dtype=float)
        prev = self.command_held
        if self._max_step < math.inf:
            c = prev + np.clip(c - prev, -self._max_step, self._max_step)
        if self._dead > 0:
            c = np.where(np.abs(c - prev) <= self._dead, prev, c)
        if s.quantization_us > 0:
            c = m.esc.quantize(c, s.quantization_us)
        c = np.clip(c, m.esc.raw_min, m.esc.raw_max)
        self.command_held = c
        return self.plant_thrust(c)


def lag_step_response(t: ArrayLike, tau: float, start: float, target: float) -> np.ndarray:
    """Closed form of a first-order lag T' = (target - T) / tau from T(0) = start: the thrust at times t [s]."""
    tt = np.asarray(t, dtype=float)
    if tau <= 0:
        return np.full_like(tt, float(target))
    return target + (start - target) * np.exp(-tt / tau)


__all__ = [
    "EQ18_COEFFICIENTS", "KGF", "EscChain", "EscChainSettings", "EscCommand", "LinearThrustMap",
    "QuadraticThrustMap", "TableThrustMap", "ThrustMap", "ThrustMapError", "eq18", "lag_step_response",
]
