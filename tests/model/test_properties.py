"""Property tests (hypothesis) of the pieces every other part relies on."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrig import coords
from uavrig.model import equations as model
from uavrig.params import Params

finite = st.floats(min_value=-50, max_value=50, allow_nan=False)
angles = st.floats(min_value=-1.5, max_value=1.5, allow_nan=False)
P = Params()


@given(T=st.floats(0, 40), M=st.floats(-2, 2), a1=st.floats(0.05, 0.5))
def test_mixer_inverts(T, M, a1):
    m = coords.motors_from_input(np.array([T, M]), a1)
    # M / a1 and back: round-off of values up to ~40 N, far below 1e-9
    np.testing.assert_allclose(coords.input_from_motors(m, a1), [T, M], atol=1e-9)
    assert m[1] >= m[0] if M > 0 else m[1] <= m[0]  # a positive torque comes from the right motor


@given(st.lists(finite, min_size=8, max_size=8))
def test_state_mapping_inverts(values):
    x = np.array(values)
    qpos, _ = coords.mujoco_from_state(x)
    assert qpos[3] == x[3] - x[2]  # MuJoCo's pendulum hinge is relative: exactly one subtraction
    # a product with a 0/1 matrix and its inverse: round-off of values up to 50, far below 1e-9
    np.testing.assert_allclose(coords.state_from_mujoco(*coords.mujoco_from_state(x)), x, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(th=angles, ph=angles)
def test_mass_matrix_is_symmetric_positive_definite(th, ph):
    M, _, _, _ = model.terms(np.array([0.0, 0.0, th, ph]), np.zeros(4), P)
    np.testing.assert_allclose(M, M.T, atol=0)  # exact: each symmetric pair is written as the same expression
    assert np.all(np.linalg.eigvalsh(M) > 0)


@settings(max_examples=50, deadline=None)
@given(th=angles, ph=angles, thd=finite, phd=finite)
def test_centrifugal_terms_do_no_work(th, ph, thd, phd):
    """qd' (h - 1/2 Mdot qd) = 0: the gyroscopic forces are workless (skew structure)."""
    q = np.array([0.0, 0.0, th, ph])
    qd = np.array([0.3, -0.2, thd, phd])
    _, h, _, _ = model.terms(q, qd, P)
    eps = 1e-6
    Mp, _, _, _ = model.terms(q + eps * qd, qd, P)
    Mm, _, _, _ = model.terms(q - eps * qd, qd, P)
    Mdot = (Mp - Mm) / (2 * eps)
    scale = 1.0 + abs(qd @ h) + abs(0.5 * qd @ Mdot @ qd)
    # central difference error ~eps^2 |qd|^3: well below 1e-6 of the terms' size
    assert abs(qd @ h - 0.5 * qd @ Mdot @ qd) / scale < 1e-6
