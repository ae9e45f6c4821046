"""The measurement as the real rig delivers it: encoder errors, absolute angle encoders, delay, dropout.

Per sample k, in this order (the scenario's noise and quantization sit between the encoders and the
dropout; see :class:`uavrig.realism.rig.RealRig`):

1. **Delay** (:class:`DelayLine`): the reading at t_k is the true output at t_k - d, d = n Ts + f Ts
   (whole samples n, a fraction f). Between two samples the output is interpolated by the cubic
   Hermite polynomial through both samples' positions and rates (the rates are part of the true state),
   accurate to fourth order in Ts; before t = 0 the rig is at its initial output.
2. **Encoders** (:class:`EncoderModel`): zero offset and scale error per output,
   y = (1 + scale_error) y_true + offset (the y encoder reads the trolley through a roller diameter,
   so a diameter error is a scale error); and, optionally, the angle encoders as the thesis read them:
   a 12-bit absolute reading of the angle plus the magnet's mounting angle, wrapped to 0..2 pi and
   truncated to whole counts of 2 pi / 4096, unwrapped (a jump of more than pi between samples is a
   wrap) and zeroed at the start of the run (the thesis's "relative angle regarding the start").
3. **Dropout** (:class:`Dropout`): with probability p per sample a reading is lost and the last
   delivered value is held; losses are counted. The draws come from their own generator, seeded from
   the scenario's seed, so turning dropout on does not change the noise draws of a run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavrig import coords
from uavrig.validate import Boolean, ListOf, Number, check_fields, setting

#: Counts per turn of the AS5048A absolute magnetic angle encoder (14-bit chip read as 12 bits by the rig).
ANGLE_COUNTS = 4096
#: The angle outputs' indices in y = [x, y, theta, phi].
ANGLE_INDICES = (2, 3)


def hermite(y0: np.ndarray, v0: np.ndarray, y1: np.ndarray, v1: np.ndarray, h: float, s: float) -> np.ndarray:
    """Cubic Hermite interpolation at s in [0, 1] between (y0, rate v0) and (y1, rate v1) h seconds apart."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * v0 + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * h * v1)


class DelayLine:
    """The true outputs delayed by ``delay`` seconds, sampled at the controller's rate.

    Args:
        delay: d >= 0 [s].
        Ts: Sample period [s].

    Feed :meth:`push` the true outputs y_k (4,) and their rates (4,) once per sample, in order; it
    returns the output (4,) at t_k - d.
    """

    def __init__(self, delay: float, Ts: float) -> None:
        if not (math.isfinite(delay) and delay >= 0):
            raise ValueError(f"measurement delay must be >= 0 s, got {delay!r}")
        self.delay, self.Ts = float(delay), float(Ts)
        ratio = self.delay / self.Ts
        whole = math.floor(ratio + 1e-9)
        self.whole = int(whole)
        self.fraction = max(0.0, ratio - whole) if abs(ratio - round(ratio)) > 1e-9 else 0.0
        self._hist: list[np.ndarray] = []

    def reset(self) -> None:
        """Forget the history (a new run)."""
        self._hist = []

    def push(self, y: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """The delayed output (4,) after the next sample's true outputs y_k (4,) and their rates (4,)."""
        self._hist.append(np.concatenate([np.asarray(y, dtype=float), np.asarray(rates, dtype=float)]))
        keep = self.whole + 2
        if len(self._hist) > keep:
            del self._hist[0]
        k = len(self._hist) - 1  # index of x_k in the history
        newer = k - self.whole  # the sample at or just after t_k - d
        if newer < 0:
            return self._hist[0][:coords.NY].copy()
        if self.fraction == 0.0:
            return self._hist[newer][:coords.NY].copy()
        older = newer - 1
        if older < 0:  # before t = 0: the rig held its initial output (at rest or not, it is all we know)
            return self._hist[0][:coords.NY].copy()
        a, b = self._hist[older], self._hist[newer]
        return hermite(a[:4], a[4:], b[:4], b[4:], self.Ts, 1.0 - self.fraction)


@dataclass(frozen=True)
class EncoderModel:
    """Zero offset, scale error and the absolute angle encoders (see the module docstring).

    Attributes:
        offset: Zero offset per output (4,) [m, m, rad, rad].
        scale_error: Relative scale error per output (4,) (0.01: reads 1 % long).
        absolute_angles: Read theta and phi as 12-bit absolute encoders, unwrapped and zeroed at the start.
        mount_angle: The magnets' mounting angles (2,) [rad] for theta and phi (where the absolute
            reading is zero); only with ``absolute_angles``.

    """

    offset: tuple[float, float, float, float] = setting(
        (0.0, 0.0, 0.0, 0.0), ListOf(Number(lo=-1.0, hi=1.0, what="zero offset in m or rad"), length=4))
    scale_error: tuple[float, float, float, float] = setting(
        (0.0, 0.0, 0.0, 0.0), ListOf(Number(lo=-0.5, hi=0.5, what="relative scale error, 0.01 = reads 1 % long"),
                                     length=4))
    absolute_angles: bool = setting(False, Boolean())
    mount_angle: tuple[float, float] = setting(
        (0.0, 0.0), ListOf(Number(lo=-2 * math.pi, hi=2 * math.pi, what="rad"), length=2))

    def __post_init__(self) -> None:
        check_fields(self, owner="sensors")

    @property
    def active(self) -> bool:
        """False when the model changes nothing."""
        return self.absolute_angles or any(self.offset) or any(self.scale_error)


def absolute_reading(angle: np.ndarray | float, mount: np.ndarray | float = 0.0) -> np.ndarray:
    """The 12-bit absolute encoder's reading [rad] in [0, 2 pi): whole counts of 2 pi / 4096, truncated."""
    res = 2 * math.pi / ANGLE_COUNTS
    counts = np.floor(np.mod(np.asarray(angle, dtype=float) + mount, 2 * math.pi) / res)
    return np.mod(counts, ANGLE_COUNTS) * res


class Encoders:
    """The stateful side of :class:`EncoderModel`: unwrapping remembers the previous reading."""

    def __init__(self, model: EncoderModel) -> None:
        self.model = model
        self._gain = 1.0 + np.asarray(model.scale_error, dtype=float)
        self._offset = np.asarray(model.offset, dtype=float)
        self._mount = np.asarray(model.mount_angle, dtype=float)
        self.reset()

    def reset(self) -> None:
        """A new run: the next reading is the first (the angles are zeroed on it)."""
        self._prev: np.ndarray | None = None
        self._turns = np.zeros(2)
        self._zero = np.zeros(2)

    def read(self, y_true: np.ndarray) -> np.ndarray:
        """The encoders' reading (4,) of the true outputs (4,)."""
        y = np.asarray(y_true, dtype=float) * self._gain + self._offset
        if self.model.absolute_angles:
            idx = list(ANGLE_INDICES)
            raw = absolute_reading(np.asarray(y_true, dtype=float)[idx], self._mount)
            if self._prev is None:
                self._zero = raw.copy()
            else:  # the Unwrap block: a jump of more than pi between two samples is a wrap
                jump = raw - self._prev
                self._turns -= np.where(jump > math.pi, 1.0, 0.0) - np.where(jump < -math.pi, 1.0, 0.0)
            self._prev = raw
            unwrapped = raw + 2 * math.pi * self._turns - self._zero
            y[idx] = unwrapped * self._gain[idx] + self._offset[idx]
        return y


class Dropout:
    """Lost readings: with probability ``p`` per sample the last delivered value is held (counted).

    Args:
        p: Probability per sample, 0 <= p < 1.
        seed: Seed of the dropout's own generator (from the scenario's seed).
        outputs: Which outputs a loss affects (indices into [x, y, theta, phi]); all four by default
            (one lost packet).

    The first sample is never lost (there is nothing to hold yet).
    """

    def __init__(self, p: float, seed: int, outputs: Sequence[int] = (0, 1, 2, 3)) -> None:
        if not (0.0 <= p < 1.0):
            raise ValueError(f"dropout probability must be in [0, 1), got {p!r}")
        self.p = float(p)
        self.seed = seed
        self.outputs = np.array(sorted(set(outputs)), dtype=int)
        self.reset()

    def reset(self) -> None:
        """A new run: generator re-seeded, count zeroed."""
        self.rng = np.random.default_rng([self.seed, 0xD20B])  # a stream of its own: noise draws unchanged
        self.count = 0
        self._last: np.ndarray | None = None

    def apply(self, y: np.ndarray) -> np.ndarray:
        """The delivered measurement (4,): ``y``, or the last delivered values where this sample was lost."""
        y = np.array(y, dtype=float)
        if self._last is not None and self.p > 0 and self.rng.random() < self.p:
            self.count += 1
            y[self.outputs] = self._last[self.outputs]
        self._last = y.copy()
        return y


__all__ = ["ANGLE_COUNTS", "DelayLine", "Dropout", "EncoderModel", "Encoders", "absolute_reading", "hermite"]
