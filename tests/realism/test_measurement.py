"""The measurement chain against closed forms: a delay's shift, unwrapped absolute encoders, dropout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavrig.realism.measurement import ANGLE_COUNTS, DelayLine, Dropout, EncoderModel, Encoders, absolute_reading

TS = 0.05
W = np.array([1.0, 2.0, 3.0, 3.2])  # [rad/s] one frequency per output, up to the load's swing (~3.15 rad/s)


def states(t: np.ndarray) -> np.ndarray:
    """Outputs sin(w t) with their exact rates w cos(w t), as the plant's true state (K, 8)."""
    tt = np.asarray(t)[:, None]
    return np.hstack([np.sin(W * tt), W * np.cos(W * tt)])


def test_whole_sample_delay_is_a_shift():
    t = TS * np.arange(40)
    x = states(t)
    line = DelayLine(3 * TS, TS)
    out = np.array([line.push(xk[:4], xk[4:]) for xk in x])
    np.testing.assert_array_equal(out[3:], x[:-3, :4])  # exactly the samples three periods earlier
    np.testing.assert_array_equal(out[:3], np.repeat(x[:1, :4], 3, axis=0))  # before t = 0: the start


@pytest.mark.parametrize("delay", [0.4 * TS, 1.25 * TS, 2.9 * TS])
def test_fractional_delay_matches_the_shifted_signal(delay):
    t = TS * np.arange(60)
    x = states(t)
    line = DelayLine(delay, TS)
    out = np.array([line.push(xk[:4], xk[4:]) for xk in x])
    start = int(math.ceil(delay / TS))
    exact = np.sin(W * (t[start:, None] - delay))
    # cubic Hermite error <= h^4 max|y''''| / 384 = 0.05^4 * 3.2^4 / 384 = 1.7e-6
    np.testing.assert_allclose(out[start:], exact, atol=2e-6)


def test_zero_delay_is_the_identity():
    x = states(TS * np.arange(5))
    line = DelayLine(0.0, TS)
    for xk in x:
        np.testing.assert_array_equal(line.push(xk[:4], xk[4:]), xk[:4])
    with pytest.raises(ValueError):
        DelayLine(-0.01, TS)


def test_offset_and_scale_error():
    enc = Encoders(EncoderModel(offset=(0.01, 0.0, 0.0, 0.0), scale_error=(0.0, 0.02, 0.0, 0.0)))
    np.testing.assert_allclose(enc.read(np.array([0.5, 0.5, 0.1, 0.2])), [0.51, 0.51, 0.1, 0.2], rtol=1e-15)


def test_absolute_reading_truncates_and_wraps():
    res = 2 * math.pi / ANGLE_COUNTS
    assert absolute_reading(0.0) == 0.0
    assert absolute_reading(1.5 * res) == pytest.approx(res)  # truncated, not rounded
    assert absolute_reading(-0.5 * res) == pytest.approx((ANGLE_COUNTS - 1) * res)  # wraps below zero
    assert 0.0 <= float(absolute_reading(2 * math.pi - 1e-15)) < 2 * math.pi


def test_absolute_angles_unwrap_through_the_wrap():
    # the magnet is mounted so that the reading wraps from 2 pi to 0 near theta = 0.05 rad
    enc = Encoders(EncoderModel(absolute_angles=True, mount_angle=(2 * math.pi - 0.05, 0.3)))
    t = np.linspace(0.0, 4.0, 81)
    theta = 0.6 * np.sin(1.5 * t) - 0.2 * t  # crosses the wrap point several times, drifting down
    phi = 0.4 * np.sin(3.1 * t)
    got = np.array([enc.read(np.array([0.0, 0.0, a, b])) for a, b in zip(theta, phi, strict=True)])
    res = 2 * math.pi / ANGLE_COUNTS
    # zeroed at the start: the reading is the change since t = 0, within one count (truncation on both ends)
    np.testing.assert_allclose(got[:, 2], theta - theta[0], atol=res + 1e-12)
    np.testing.assert_allclose(got[:, 3], phi - phi[0], atol=res + 1e-12)


def test_dropout_holds_counts_and_is_seeded():
    ys = [np.full(4, float(k)) for k in range(2000)]
    d = Dropout(0.1, seed=3)
    out = np.array([d.apply(y) for y in ys])
    lost = np.nonzero(out[:, 0] != np.arange(2000))[0]
    assert d.count == lost.size
    assert 150 < d.count < 250  # binomial(1999, 0.1): mean 200, sd 13.4; this band is 3.7 sd wide each side
    assert np.all(out[lost, 0] == out[lost - 1, 0])  # a lost sample holds the last delivered value
    d2 = Dropout(0.1, seed=3)
    np.testing.assert_array_equal([d2.apply(y) for y in ys], out)  # same seed, same losses
    part = Dropout(0.5, seed=1, outputs=(2, 3))
    outp = np.array([part.apply(y) for y in ys[:50]])
    np.testing.assert_array_equal(outp[:, :2], np.array(ys[:50])[:, :2])  # x, y never lost
    assert part.count > 0
