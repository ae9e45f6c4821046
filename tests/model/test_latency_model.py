"""The hover model with latency (uavrig.model.latency): exact at the samples."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from uavrig.model.latency import Latency, latency_model
from uavrig.model.linearize import linearize
from uavrig.params import Params

TS = 0.05
H = 1e-3  # the reference's step: every delay below is a whole number of these


def _reference_outputs(lin, lat: Latency, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """y_k = C x(t_k - d_m) and x(t_k) of the rig under the commands U (K, 2) sent at t_k, by another
    route: the lag and the rig stepped together over 1 ms steps (exact for a piecewise-constant command,
    the delays falling on the steps), the command applied d_c after it was sent."""
    n, m = 8, 2
    tau = lat.motor_tau
    if tau > 0:
        A = np.block([[lin.A_c, lin.B_c], [np.zeros((m, n)), -np.eye(m) / tau]])
        B = np.vstack([np.zeros((n, m)), np.eye(m) / tau])
    else:
        A, B = lin.A_c, lin.B_c
    na = A.shape[0]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, na + m))]]) * H)
    steps = int(round(TS / H))
    d_c, d_m = int(round(lat.command_delay / H)), int(round(lat.measurement_delay / H))
    K = U.shape[0]
    xs = [np.zeros(na)]
    for j in range(K * steps):
        k_sent = (j - d_c) // steps  # the command acting on step j
        u = U[k_sent] if k_sent >= 0 else np.zeros(m)
        xs.append((E @ np.concatenate([xs[-1], u]))[:na])
    X = np.array(xs)
    y = np.array([lin.C_d @ X[max(k * steps - d_m, 0), :n] for k in range(K)])
    return y, X[[k * steps for k in range(K)], :n]


@pytest.mark.parametrize("lat", [Latency(0.0, 0.0, 0.0), Latency(0.04, 0.01, 0.01), Latency(0.0, 0.05, 0.0),
                                 Latency(0.03, 0.063, 0.027), Latency(0.012, 0.0, 0.071)])
def test_latency_model_is_exact_at_the_samples(lat: Latency) -> None:
    """The model's outputs C_z z_k and present state P_now z_k equal the reference's to 1e-9 (both exact;
    the difference is round-off over 30 samples of outputs of order 1)."""
    lin = linearize(Params(), Ts=TS)
    mdl = latency_model(lin.A_c, lin.B_c, lin.C_d, TS, lat)
    U = np.random.default_rng(0).normal(size=(30, 2)) * [1.0, 0.1]
    y_ref, x_ref = _reference_outputs(lin, lat, U)
    z = np.zeros(mdl.n_z)
    for k in range(U.shape[0]):
        assert np.allclose(mdl.C_z @ z, y_ref[k], rtol=0, atol=1e-9), k
        assert np.allclose(mdl.P_now @ z, x_ref[k], rtol=0, atol=1e-9), k
        z = mdl.A_z @ z + mdl.B_z @ U[k]


def test_latency_model_sizes() -> None:
    """The states added: 2 for a motor lag, 2 per sample a command is in flight (command plus measurement
    delay, a fraction counting as a whole sample); none without latency (the thesis's model)."""
    lin = linearize(Params(), Ts=TS)
    assert latency_model(lin.A_c, lin.B_c, lin.C_d, TS, Latency()).n_z == 8
    assert np.allclose(latency_model(lin.A_c, lin.B_c, lin.C_d, TS, Latency()).A_z, lin.A_d, atol=1e-12)
    assert latency_model(lin.A_c, lin.B_c, lin.C_d, TS, Latency(0.04, 0.01, 0.01)).n_z == 8 + 2 + 2
    assert latency_model(lin.A_c, lin.B_c, lin.C_d, TS, Latency(0.0, 0.05, 0.0)).n_z == 8 + 2
    assert latency_model(lin.A_c, lin.B_c, lin.C_d, TS, Latency(0.0, 0.06, 0.01)).n_z == 8 + 4
