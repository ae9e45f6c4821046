"""Thrust maps against closed forms: the parabola's vertex and roots, the quadratic formula, round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavrig.params import Params
from uavrig.realism.actuators import (
    EQ18_COEFFICIENTS,
    KGF,
    EscCommand,
    QuadraticThrustMap,
    TableThrustMap,
    ThrustMap,
    ThrustMapError,
    eq18,
)

A, B, D = EQ18_COEFFICIENTS


def test_eq18_range_is_the_rising_non_negative_part():
    m = eq18()
    vertex_c = -B / (2 * A)  # closed form of the parabola's vertex
    vertex_T = D - B * B / (4 * A)
    roots = sorted(np.roots([A, B, D]).real)
    lo, hi = m.command_range
    # 1e-9 relative: the same formulas in a different order; only round-off separates them
    assert lo == pytest.approx(roots[0], rel=1e-9)
    assert hi == pytest.approx(vertex_c, rel=1e-9)
    assert m.peak_thrust == pytest.approx(vertex_T * KGF, rel=1e-12)
    assert m.thrust_range[0] == pytest.approx(0.0, abs=1e-12)
    # the figures docs/lab.md quotes: about 1.29 kgf at c = 145.8, zero thrust below c = 31.4
    assert round(vertex_c, 1) == 145.8 and round(vertex_T, 3) == 1.291 and round(roots[0], 1) == 31.4


def test_eq18_thrust_is_the_polynomial_inside_and_clipped_outside():
    m = eq18()
    c = np.linspace(*m.command_range, 101)
    np.testing.assert_allclose(m.thrust(c), KGF * (A * c**2 + B * c + D), rtol=1e-12, atol=1e-12)
    assert m.thrust(0.0) == 0.0 and m.thrust(20.0) == 0.0  # below the root: no thrust, not a negative one
    assert m.thrust(180.0) == m.peak_thrust  # past the vertex the fit would fall; the map holds the peak


def test_eq18_inverse_is_the_quadratic_formula_and_round_trips():
    m = eq18()
    T = np.linspace(0.0, m.peak_thrust, 201)
    tk = T / KGF
    textbook = (-B + np.sqrt(np.maximum(B * B - 4 * A * (D - tk), 0.0))) / (2 * A)  # the root below the vertex
    # 1e-9 relative: the module's cancellation-free form and the textbook form differ only in round-off
    np.testing.assert_allclose(m.command(T), textbook, rtol=1e-9)
    np.testing.assert_allclose(m.thrust(m.command(T)), T, rtol=1e-12, atol=1e-11)
    c = np.linspace(*m.command_range, 77)
    np.testing.assert_allclose(m.command(m.thrust(c)), c, rtol=1e-9)


def test_inverse_clips_to_the_map_range():
    m = eq18()
    lo, hi = m.command_range
    assert m.command(-5.0) == pytest.approx(lo) and m.command(100.0) == pytest.approx(hi)
    assert m.command_normalized(m.peak_thrust) == pytest.approx(hi / 180.0)
    assert isinstance(m, ThrustMap)


def test_quadratic_in_newtons_and_a_straight_line():
    line = QuadraticThrustMap(0.0, 0.1, -1.0, unit="N")  # T = 0.1 c - 1, zero at c = 10
    assert line.command_range == pytest.approx((10.0, 180.0))
    assert line.vertex is None
    assert line.command(5.0) == pytest.approx(60.0, rel=1e-12)
    sub = eq18().__class__(*EQ18_COEFFICIENTS, command_range=(50.0, 120.0))
    assert sub.command_range == (50.0, 120.0)
    assert sub.thrust_range[0] == pytest.approx(KGF * (A * 2500 + B * 50 + D))


@pytest.mark.parametrize("kwargs, words", [
    ({"a": 0.0, "b": -0.1, "d": 5.0}, "does not rise"),
    ({"a": 1e-4, "b": 0.0, "d": -100.0}, "does not rise"),
    ({"a": A, "b": B, "d": D, "command_range": (20.0, 100.0)}, "leaves the part"),
    ({"a": A, "b": B, "d": D, "command_range": (50.0, 160.0)}, "leaves the part"),
    ({"a": float("nan"), "b": B, "d": D}, "coefficient a"),
    ({"a": A, "b": B, "d": D, "unit": "lbf"}, "unit"),
])
def test_quadratic_refuses_maps_without_an_inverse(kwargs, words):
    with pytest.raises(ThrustMapError, match=words):
        QuadraticThrustMap(**kwargs)


def test_esc_command_conversions():
    esc = EscCommand()
    assert esc.raw_per_us == pytest.approx(0.18)
    assert esc.pulse_us(90.0) == pytest.approx(1500.0)
    assert esc.raw(esc.normalized(123.4)) == pytest.approx(123.4)
    q = esc.quantize(np.array([92.0, 92.1, 92.2]))
    # 1 us steps are 0.18 raw: 92.0 -> 1511.1 us -> 1511 us -> 91.98
    np.testing.assert_allclose(q, [91.98, 92.16, 92.16], atol=1e-12)
    np.testing.assert_allclose(esc.quantize(q), q, atol=1e-12)  # idempotent
    with pytest.raises(ThrustMapError):
        EscCommand(raw_min=10.0, raw_max=10.0)


@pytest.mark.parametrize("interpolation", ["pchip", "linear"])
def test_table_map_round_trips_and_rises(interpolation):
    ref = eq18()
    c = np.linspace(35.0, 145.0, 23)
    table = TableThrustMap(c, ref.thrust(c), interpolation=interpolation)
    assert table.command_range == (35.0, 145.0)
    # at the measured points the interpolant is the measurement (1e-12: round-off only)
    np.testing.assert_allclose(table.thrust(c), ref.thrust(c), rtol=1e-12)
    dense = np.linspace(30.0, 150.0, 2001)
    assert np.all(np.diff(table.thrust(dense)) >= 0)  # monotone interpolation: never falls between points
    T = np.linspace(*table.thrust_range, 301)
    np.testing.assert_allclose(table.thrust(table.command(T)), T, rtol=1e-12, atol=1e-10)
    cc = np.linspace(35.0, 145.0, 97)
    np.testing.assert_allclose(table.command(table.thrust(cc)), cc, rtol=1e-10)
    # 23 points 5 raw units apart on eq. 18: PCHIP within 5 mN, chords within 40 mN (the parabola's
    # curvature 2|a| KGF h^2 / 8 = 6 mN per segment bounds the chord error; PCHIP's slopes are estimated)
    err = np.max(np.abs(table.thrust(dense[(dense >= 35) & (dense <= 145)]) - ref.thrust(dense[(dense >= 35)
                                                                                             & (dense <= 145)])))
    assert err < (0.005 if interpolation == "pchip" else 0.04)
    assert table.command(-1.0) == pytest.approx(35.0, abs=1e-9) and table.command(1e3) == pytest.approx(145.0, abs=1e-9)


def test_linear_table_inverse_is_the_swapped_table():
    t = TableThrustMap([40.0, 80.0, 120.0], [0.5, 6.0, 11.0], interpolation="linear")
    assert t.command(3.25) == pytest.approx(60.0)
    assert t.thrust(100.0) == pytest.approx(8.5)


def test_table_from_csv(tmp_path):
    f = tmp_path / "stand.csv"
    f.write_text("# thrust stand, one motor\ncommand,thrust_kgf,note\n40,0.2,a\n80,0.8,b\n80,0.82,repeat\n"
                 "120,1.2,c\n")
    t = TableThrustMap.from_csv(f, interpolation="linear")
    np.testing.assert_allclose(t.thrusts, np.array([0.2, 0.81, 1.2]) * KGF)
    assert t.peak_thrust == pytest.approx(1.2 * KGF)
    bad = tmp_path / "bad.csv"
    bad.write_text("command,thrust_N\n40,2\n80,1\n")
    with pytest.raises(ThrustMapError, match="strictly increasing"):
        TableThrustMap.from_csv(bad)
    nohdr = tmp_path / "nohdr.csv"
    nohdr.write_text("c,T\n1,2\n")
    with pytest.raises(ThrustMapError, match="header"):
        TableThrustMap.from_csv(nohdr)
    junk = tmp_path / "junk.csv"
    junk.write_text("command,thrust_N\n40,x\n")
    with pytest.raises(ThrustMapError, match="data row 2"):
        TableThrustMap.from_csv(junk)
    with pytest.raises(ThrustMapError, match="cannot read"):
        TableThrustMap.from_csv(tmp_path / "missing.csv")


def test_hover_needs_most_of_eq18():
    """Eq. 18's peak against the thesis's 1.8 kgf and the hover thrust per motor (Table 1 masses)."""
    hover_per_motor = Params().hover_thrust / 2
    m = eq18()
    assert m.peak_thrust / KGF < 1.8
    assert 0.75 < hover_per_motor / m.peak_thrust < 0.80  # 9.91 N of 12.66 N: 78 % of the map's peak
    assert math.isclose(m.command(hover_per_motor), 92.42, abs_tol=0.01)


# --- the motor lag (MuJoCo actuator dynamics) and the ESC chain -----------------------------------------

@pytest.mark.parametrize("integrator, tol", [("RK4", 1e-6), ("Euler", 1e-10), ("implicitfast", 1e-10)])
def test_motor_lag_is_the_first_order_step_response(integrator, tol):
    """The propeller thrust after a step of the control follows T + (T0 - T) exp(-t / tau).

    Tolerances: Euler/implicitfast step the filter exactly (round-off only); RK4 integrates it with
    the state, a fourth-order error of about 5e-9 N on this 10 N step at dt/tau = 0.02.
    """
    from uavrig import coords
    from uavrig.model.plant import Plant
    from uavrig.realism.actuators import lag_step_response

    p = Params()
    plant = Plant(p, integrator=integrator, scene=False, motor_tau=0.05)
    hover = np.array(plant.motor_thrusts)
    np.testing.assert_allclose(hover, 0.5 * p.hover_thrust)  # starts settled at hover
    target = np.array([14.0, 6.0])
    plant.apply(coords.input_from_motors(target, p.a1))
    got = []
    for _ in range(200):
        plant.step(1)
        got.append(plant.motor_thrusts)
    t = plant.timestep * np.arange(1, 201)
    exact = np.stack([lag_step_response(t, 0.05, hover[i], target[i]) for i in range(2)], axis=1)
    np.testing.assert_allclose(np.array(got), exact, atol=tol)


def test_no_lag_leaves_the_model_without_activations():
    from uavrig.model.plant import Plant

    plant = Plant(Params(), scene=False)
    assert plant.model.na == 0
    with pytest.raises(ValueError, match="motor time constant"):
        Plant(Params(), scene=False, motor_tau=-1.0)


def test_esc_chain_rate_limit_quantization_dead_band():
    from uavrig.realism.actuators import EscChain, EscChainSettings, LinearThrustMap

    m = LinearThrustMap(18.0)  # 0..18 N over 0..180 raw: 0.1 N per raw unit, 0.018 N per us
    chain = EscChain(m, EscChainSettings(rate_limit=1.0), Ts=0.05)  # 5 % of the range = 9 raw per sample
    chain.reset([9.0, 9.0])
    out = [chain.step([18.0, 0.0]) for _ in range(3)]
    np.testing.assert_allclose(out, [[9.9, 8.1], [10.8, 7.2], [11.7, 6.3]], atol=1e-12)  # a ramp, not a jump
    assert chain.clips == 0
    chain.step([30.0, 0.0])
    assert chain.clips == 1  # a demand above the map's range is clipped and counted
    q = EscChain(m, EscChainSettings(quantization_us=1.0), Ts=0.05)  # 0.18 raw = 0.018 N per step
    np.testing.assert_allclose(q.step([9.005, 9.02]), [0.018 * 500, 0.018 * 501], atol=1e-12)
    db = EscChain(m, EscChainSettings(dead_band_us=5.0), Ts=0.05)  # 5 us = 0.9 raw = 0.09 N
    db.reset([9.0, 9.0])
    np.testing.assert_allclose(db.step([9.05, 9.2]), [9.0, 9.2], atol=1e-12)  # the small change is ignored


def test_esc_chain_map_error():
    from uavrig.realism.actuators import EscChain, EscChainSettings

    m = eq18()
    c = EscChain(m, EscChainSettings(thrust_scale=0.9), Ts=0.05)
    np.testing.assert_allclose(c.step([9.0, 10.0]), [8.1, 9.0], rtol=1e-12)
    off = EscChain(m, EscChainSettings(command_offset=2.0), Ts=0.05)
    got = off.step([9.0, 9.0])
    np.testing.assert_allclose(got, m.thrust(m.command(9.0) - 2.0), rtol=1e-12)
    assert got[0] < 9.0
