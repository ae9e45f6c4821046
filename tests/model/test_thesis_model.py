"""The thesis's printed model as a variant of the one model: Appendix B to every printed digit.

``thesis_params()`` is the ``thesis-design`` parameter set (m1 = 0.2 kg, I_S1 = m1 l^2 = 0.098 kg m^2,
damping on the absolute pendulum rate) with the three Appendix A errata switched on; its analytic
linearization about hover, discretized at Ts = 0.05 s, must round to each printed entry of Appendix B.
"""

from __future__ import annotations

import numpy as np
import pytest

from uavrig.model import equations
from uavrig.model.linearize import linearize
from uavrig.params import APPENDIX_A_ERRATA, MODEL_ERRATA, Params, ParamsError, parameter_set, thesis_params
from uavrig.thesis import printed


def _matrices(p: Params) -> dict[str, np.ndarray]:
    lin = linearize(p, source="analytic")
    return {"A_c": lin.A_c, "B_c": lin.B_c, "A_d": lin.A_d, "B_d": lin.B_d}


def _mismatches(p: Params) -> list[str]:
    """Every entry of Appendix B that ``p``'s linearization does not round to (with the sign of a printed -0.00)."""
    ours = _matrices(p)
    bad = []
    for name, rows in printed.APPENDIX_B.items():
        for i, row in enumerate(rows):
            for j, text in enumerate(row):
                v = float(ours[name][i, j])
                r = printed.round_to(v, printed.decimals(text))
                if abs(r - float(text)) > 1e-12 or (text.startswith("-") and not v < 0):
                    bad.append(f"{name}[{i + 1},{j + 1}] = {v:.5f}, printed {text}")
    return bad


def test_appendix_b_entry_by_entry() -> None:
    """All 160 printed entries (A_c, A_d 64 each, B_c, B_d 16 each): exact after rounding, no tolerance."""
    assert _mismatches(thesis_params()) == []


def test_table1_mass_gives_no_fit() -> None:
    """With Table 1's m1 = 0.3 kg no I_S1 reproduces Appendix B (the identification needs m1 = 0.2 kg)."""
    for I_S1 in np.linspace(0.02, 0.3, 6):
        p = thesis_params().replace(m1=0.3, I_S1=float(I_S1))
        assert _mismatches(p), f"I_S1 = {I_S1}"


def test_correct_model_does_not_give_appendix_b() -> None:
    """Without the errata the same parameters miss the gravity entries (so the errata are what it shows)."""
    bad = _mismatches(parameter_set("thesis-design"))
    assert any("A_c[8,4]" in b for b in bad)  # phidd/phi: g l m1 (-7.37) instead of the printed g l m2 (-26.54)


def test_errata_are_off_by_default_and_canonical() -> None:
    assert Params().errata == ()
    p = Params().replace(errata=["appA-Q4", "appA-G14", "appA-Q3", "appA-Q4"])
    assert p.errata == APPENDIX_A_ERRATA  # MODEL_ERRATA's order, each once
    assert hash(p) == hash(Params().replace(errata=APPENDIX_A_ERRATA))
    with pytest.raises(ParamsError, match="errata"):
        Params().with_overrides({"errata": ["no-such"]}, source="test")
    with pytest.raises(ParamsError, match="errata"):
        Params().with_overrides({"errata": "appA-Q3"}, source="test")


def test_correct_model_unchanged_by_the_variant_code() -> None:
    """No errata: f is the Lagrangian of docs/model.md (the energy balance holds to round-off)."""
    p = Params(phi_damping="absolute")
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=8) * 0.3
        u = np.array([20.0, 0.1])
        M, h, Q, L = equations.terms(x[:4], x[4:], p)
        qdd = equations.f(x, u, p)[4:]
        # M qdd + D qd + h + Q = L u
        np.testing.assert_allclose(M @ qdd + equations.damping_matrix(p) @ x[4:] + h + Q, L @ u, atol=1e-12)


@pytest.mark.parametrize("name", sorted(MODEL_ERRATA))
def test_each_erratum_changes_the_model(name: str) -> None:
    """Each named term changes the model at a general state, the same in numpy and CasADi."""
    p0 = Params()
    p1 = Params().replace(errata=[name])
    x = np.array([0.1, 0.2, 0.3, -0.25, 0.1, -0.1, 0.7, -0.5])
    u = np.array([21.0, 0.2])
    assert not np.allclose(equations.f(x, u, p0), equations.f(x, u, p1))
    assert np.array_equal(equations.casadi_f(p1)(x, u).full().ravel().round(9),
                          equations.f(x, u, p1).round(9))  # numpy and CasADi: the same expressions


def test_the_nmpc_and_the_identification_build_on_the_same_terms() -> None:
    """The NMPC's parametric dynamics and the identification's locked model read the errata through the
    model's own terms (casadi_terms): on the thesis's model they step as the model does (to 1e-12)."""
    from uavrig.identify.simulate import simulate
    from uavrig.nmpc.ocp import SymbolicParams, discrete_dynamics, param_vector

    p = thesis_params()
    x = np.array([0.05, 0.02, 0.1, -0.2, 0.1, 0.0, 0.3, -0.4])
    v = np.array([19.0, 0.1])
    ref = np.array(equations.discrete_model(p, 0.05, 5)(x, v)).ravel()
    nmpc = np.array(discrete_dynamics(SymbolicParams(p), 0.05, 5)(x, v, param_vector(p))).ravel()
    assert np.max(np.abs(nmpc - ref)) < 1e-12
    # the pendulum alone (x, y, theta locked): the identification's model swings at the printed model's rate
    t = np.linspace(0.0, 2.0, 201)
    phi = simulate(p, {"x": 0.0, "y": 0.0, "theta": 0.0}, np.array([0.1, 0.0]), t, np.zeros((201, 2)))[:, 0]
    phi_correct = simulate(p.replace(errata=()), {"x": 0.0, "y": 0.0, "theta": 0.0}, np.array([0.1, 0.0]), t,
                           np.zeros((201, 2)))[:, 0]
    # locked hinge: omega^2 = g l m2 / (2 m1 l^2) printed (5.0 rad/s) against g l m1 / (2 m1 l^2) (2.6 rad/s)
    first_zero = [t[np.argmax(np.sign(s) != np.sign(s[0]))] for s in (phi, phi_correct)]
    assert first_zero[0] < 0.7 * first_zero[1]
