"""The thesis's closed-loop poles from its design model: pole sets 1-3 (eq. 38, 40, 42) and the LQR designs
1, 2 and 3-as-run (eq. 54, 57, 60) to the printed digits."""

from __future__ import annotations

import pytest
from uavrig.controllers._linear_design import match_poles

from uavrig.thesis import designs, printed

#: The printed LQR poles our design does not round to exactly: each is one unit of the last printed digit
#: off (ours in brackets): design1 0.867 (0.86621) and 0.743 (0.74387), design2 0.625 (0.62446) and 0.423
#: (0.42245), design3-as-run 0.722 (0.72258). docs/thesis.md discusses them.
ONE_DIGIT_OFF = {("design1", "0.867+0.144j"), ("design1", "0.743"), ("design2", "0.625+0.291j"),
                 ("design2", "0.423"), ("design3-as-run", "0.722+0.089j")}


@pytest.mark.parametrize("preset", ["design1", "design2", "design3-as-run"])
def test_lqr_poles_to_the_printed_digits(preset: str) -> None:
    ctrl = designs.build("lqr", preset)
    texts = printed.LQR_POLES[preset.removesuffix("-as-run")]
    for text, z in designs.match_printed(ctrl.poles()["closed loop"], texts):
        re, im, dr, di = printed.parse_pole(text)
        exact = designs.format_pole(z, text) == text
        if (preset, text) in ONE_DIGIT_OFF:
            assert not exact, (preset, text, z)  # if it rounds now, the list above is out of date
            assert abs(z.real - re) <= 10.0**-dr and abs(abs(z.imag) - im) <= 10.0**-max(di, 1), (preset, text, z)
        else:
            assert exact, (preset, text, z)


def test_design3_as_printed_is_not_eq_60() -> None:
    """Q3, R3 as printed (eq. 58-59) miss eq. 60 by up to 0.19 (the pair 0.541+-0.304i lands at 0.727+-0.213i)."""
    ctrl = designs.build("lqr", "design3")
    worst = max(abs(complex(*printed.parse_pole(t)[:2]) - z)
                for t, z in designs.match_printed(ctrl.poles()["closed loop"], printed.LQR_POLES["design3"]))
    assert worst > 0.1


@pytest.mark.parametrize("preset", ["poles1", "poles2", "poles3"])
def test_pole_sets_are_placed(preset: str) -> None:
    """eig(A_aug - B_aug K) on the thesis model rounds to every requested pole of eq. 38, 40, 42, and the
    observer's to 0.2 times the first eight (eq. 39, 41, 43)."""
    ctrl = designs.build("pole-placement", preset)
    poles = ctrl.poles()
    for text, z in designs.match_printed(poles["closed loop"], printed.PLACE_POLES[preset]):
        assert designs.format_pole(z, text) == text
    requested = ctrl.requested_poles["observer"]
    assert match_poles(poles["observer"], requested) < 1e-6  # placed: within 1e-6 (POLE_TOL is 1e-5)


def test_parametric_placement_places_the_poles() -> None:
    """The free-eigenvector gains of the place-freedom study place the same poles as place() (to 1e-5)."""
    import numpy as np
    from uavrig.controllers._linear import augment

    from uavrig.thesis.place_freedom import parametric_gain

    lin = designs.design_model().linear
    A, B, _ = augment(lin.A_d, lin.B_d, lin.C_d)
    p = designs.build("pole-placement", "poles1").requested_poles["closed loop"]
    K1, K2 = (parametric_gain(A, B, p, np.random.default_rng(s)) for s in (0, 1))
    assert match_poles(np.linalg.eigvals(A - B @ K1), p) < 1e-5 and match_poles(np.linalg.eigvals(A - B @ K2), p) < 1e-5
    assert np.abs(K1 - K2).max() > 1.0  # the same poles, another gain
