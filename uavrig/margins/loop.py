"""The loop broken at the plant input: a design's linear feedback law, the rig's model, their margins.

A design reports its law about hover as a :class:`FeedbackLaw` (estimator, commands in flight,
integrator, state feedback: the loop of the linear controllers, ``controllers/_linear_law.py`` and
``controllers/_linear_latency.py``, without the motors' saturation). :func:`plant_model` is the
rig's hover model with the latency of the rig it flies (motor lag, command delay, measurement
delay), exact at the samples. The loop transfer function at the plant input is L = -K P (the
return ratio: the closed loop is stable when I + L is, python-control's convention).
:func:`loop_margins` gives a SISO loop's gain, phase, disk and delay margins from its frequency
response; :func:`perturbed_stable` decides stability under a gain, a phase rotation or an added
delay by the closed loop's eigenvalues, which is how the margins are checked and how the
simultaneous ("both motors") margins are found.
"""

from __future__ import annotations

import math

import numpy as np

from uavrig.controller import FeedbackLaw
from uavrig.model.latency import Latency, latency_model


def plant_model(A_c: np.ndarray, B_c: np.ndarray, C: np.ndarray, Ts: float, motor_tau: float = 0.0,
                command_delay: float | tuple[float, float] = 0.0, measurement_delay: float = 0.0,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of the rig's discrete hover model from its input (2) to dy (4) with its latency
    (:func:`uavrig.model.latency.latency_model`: exact at the samples).

    The input is what B_c takes: du = [dT, dM], or the motor commands with B_c times the mixer;
    ``command_delay`` may be one delay per input.
    """
    per_input = None if np.ndim(command_delay) == 0 else tuple(command_delay)  # type: ignore[arg-type]
    common = float(command_delay) if per_input is None else 0.0  # type: ignore[arg-type]
    mdl = latency_model(A_c, B_c, C, Ts, Latency(motor_tau, common, measurement_delay), command_delays=per_input,
                        present=False)
    return mdl.A_z, mdl.B_z, mdl.C_z


def loop_system(law: FeedbackLaw, plant: tuple[np.ndarray, np.ndarray, np.ndarray],
                mix: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of L = -K P broken at the plant input (D = 0: the plant has no feedthrough).

    With ``mix`` (2, 2), u = mix f, the plant takes the motor commands f (its B is B_c times the
    mixer) and the loop is broken at the motors: input f, output the law's motor commands.
    """
    Ap, Bp, Cp = plant
    Ak, Bk, Ck, Dk = law.system()
    n_p, n_k = Ap.shape[0], Ak.shape[0]
    A = np.block([[Ap, np.zeros((n_p, n_k))], [Bk @ Cp, Ak]])
    B = np.vstack([Bp, np.zeros((n_k, Bp.shape[1]))])
    Cl = -np.hstack([Dk @ Cp, Ck])
    if mix is not None:
        Cl = np.linalg.solve(mix, Cl)
    return A, B, Cl


def closed_loop_radius(A: np.ndarray, B: np.ndarray, C: np.ndarray, delta: np.ndarray) -> float:
    """Spectral radius of the loop closed with the input perturbation ``delta`` (2, 2, complex allowed):
    w = -delta y_L, so A_cl = A - B delta C.
    """
    return float(np.max(np.abs(np.linalg.eigvals(A - B @ delta @ C))))


def perturbed_stable(A: np.ndarray, B: np.ndarray, C: np.ndarray, delta: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether the loop (A, B, C) closed through ``delta`` is asymptotically stable (radius < 1 - tol)."""
    return closed_loop_radius(A, B, C, delta) < 1.0 - tol


def frequency_grid(Ts: float, n: int = 4000) -> np.ndarray:
    """Frequencies [rad/s] from 1e-3 rad/s to the Nyquist frequency pi / Ts, log-spaced (both ends in)."""
    return np.logspace(-3, math.log10(math.pi / Ts), n)


def siso_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, Ts: float, omega: np.ndarray) -> np.ndarray:
    """L(e^{j w Ts}) of the SISO discrete loop (A, B (n, 1), C (1, n)) at ``omega`` (complex (len,))."""
    n = A.shape[0]
    z = np.exp(1j * omega * Ts)
    z[np.abs(omega * Ts - math.pi) < 1e-12] = -1.0  # at the Nyquist frequency L of a real loop is real
    out = np.empty(z.size, dtype=complex)
    I = np.eye(n)
    for i, zi in enumerate(z):
        out[i] = (C @ np.linalg.solve(zi * I - A, B))[0, 0]
    return out


def loop_margins(A: np.ndarray, B: np.ndarray, C: np.ndarray, Ts: float, omega: np.ndarray | None = None
                 ) -> dict[str, float | None]:
    """Gain, phase, disk and delay margins of a SISO discrete loop L = C (zI - A)^-1 B (negative feedback).

    Gain and phase margins by ``control.stability_margins`` on the loop's frequency response (an FRD:
    on the state-space form it returned wrong margins for loops of this kind), the disk margin
    (balanced, skew 0) by ``control.disk_margins``, the delay margin as the smallest phase margin over
    the gain crossovers divided by its crossover frequency. A margin that does not exist (the gain
    never crosses 1, the phase never -180 deg) is None (infinite).

    Returns:
        ``gain_margin_db`` (the smaller of the upward and downward margins' 20 log10), ``phase_margin_deg``,
        ``disk_margin`` (alpha), ``disk_gain_margin_db``, ``disk_phase_margin_deg``, ``delay_margin_ms``,
        ``crossover_rad_s``.

    """
    import control

    omega = frequency_grid(Ts) if omega is None else np.asarray(omega, dtype=float)
    resp = siso_response(A, B, C, Ts, omega)
    frd = control.frd(resp, omega, dt=Ts)
    gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(frd)
    sys = control.ss(A, B, C, np.zeros((1, 1)), Ts)
    dm, dgm, dpm = control.disk_margins(sys, omega, skew=0.0)
    gm_db = _gain_margin_db(resp)
    delay_ms, w_c = _delay_margin(resp, omega)
    return {
        "gain_margin_db": gm_db,
        "phase_margin_deg": None if not np.isfinite(pm) else float(pm),
        "disk_margin": float(dm),
        "disk_gain_margin_db": None if not np.isfinite(dgm) else float(dgm),
        "disk_phase_margin_deg": None if not np.isfinite(dpm) else float(dpm),
        "delay_margin_ms": delay_ms,
        "crossover_rad_s": w_c if w_c is not None else (None if not np.isfinite(wgc) else float(wgc)),
        "gain_margin_control": None if not np.isfinite(gm) else float(gm),
    }


def _gain_margin_db(resp: np.ndarray) -> float | None:
    """The smallest |20 log10 (1/|L|)| over the -180 deg crossings of L (both the upward margin at |L| < 1
    and the downward one at |L| > 1), interpolated between grid points; None when the phase never crosses.
    """
    im = resp.imag
    best: float | None = None
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) <= 0)[0]:
        a, b = resp[i], resp[i + 1]
        t = 0.0 if im[i] == im[i + 1] else im[i] / (im[i] - im[i + 1])
        re = a.real + t * (b.real - a.real)
        if re >= 0:
            continue
        g = abs(20 * math.log10(-re))
        best = g if best is None else min(best, g)
    return best


def _delay_margin(resp: np.ndarray, omega: np.ndarray) -> tuple[float | None, float | None]:
    """(delay margin [ms], its crossover [rad/s]): min over the gain crossovers of PM / w."""
    mag = np.abs(resp)
    best: tuple[float, float] | None = None
    for i in np.nonzero((mag[:-1] - 1) * (mag[1:] - 1) <= 0)[0]:
        if mag[i] == mag[i + 1]:
            continue
        t = (1 - mag[i]) / (mag[i + 1] - mag[i])
        w = omega[i] + t * (omega[i + 1] - omega[i])
        ph = np.angle(resp[i] + t * (resp[i + 1] - resp[i]))  # phase of L at the crossing, (-pi, pi]
        pm = (ph + math.pi) % (2 * math.pi)  # the phase left before -180 deg, 0..2 pi
        d = pm / w
        if best is None or d < best[0]:
            best = (d, w)
    if best is None:
        return None, None
    return 1e3 * best[0], best[1]
