"""The margins of a design's loop broken at the plant input, per loop (``uavrig analyze --margins``).

:func:`margins` takes a design's :class:`~uavrig.margins.loop.FeedbackLaw` and the rig it flies (its
hover model and latency) and returns, per loop, the gain, phase, disk and delay margins:

- ``left_motor`` and ``right_motor``: the loop broken at one motor's command, the other motor's
  loop closed (SISO; frequency response: :func:`~uavrig.margins.loop.loop_margins`);
- ``both_motors``: the same perturbation on both motors at once, found by the closed loop's
  eigenvalues (a gain, a phase rotation e^(j theta), an added command delay in the exact sampled
  model), and the multi-loop disk margin of python-control's ``disk_margins`` (independent
  perturbations on each motor: slycot's mu bound).

Every number is checked by eigenvalues in ``tests/test_margins.py``; docs/robust.md explains them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from uavrig.margins.loop import (
    FeedbackLaw,
    closed_loop_radius,
    frequency_grid,
    loop_margins,
    loop_system,
    perturbed_stable,
    plant_model,
)

#: The loops reported, in order.
LOOPS: tuple[str, ...] = ("left_motor", "right_motor", "both_motors")
MARGIN_KEYS: tuple[str, ...] = ("gain_margin_db", "phase_margin_deg", "disk_margin", "delay_margin_ms")
DELAY_SEARCH_MAX = 1.0  # [s] the largest added delay searched for the simultaneous delay margin


def _mix(a1: float) -> np.ndarray:
    """U = [T, M] = mix [f_left, f_right]."""
    return np.array([[1.0, 1.0], [-a1, a1]])


def _siso(A: np.ndarray, B: np.ndarray, C: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Channel i of the 2x2 loop (A, B, C) with the other channel closed (unit negative feedback)."""
    j = 1 - i
    Aj = A - np.outer(B[:, j], C[j])
    return Aj, B[:, [i]], C[[i]]


def _scan(stable: Any, lo: float, hi: float, n: int, *, log: bool, halvings: int = 30) -> float | None:
    """The first value in (lo, hi] (from lo outwards) where ``stable(v)`` turns False on an n-point grid,
    refined by ``halvings`` bisections; None when it stays stable up to hi.
    """
    grid = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    prev = grid[0]
    for v in grid[1:]:
        if not stable(v):
            a, b = prev, v
            for _ in range(halvings):
                mid = math.sqrt(a * b) if log and a > 0 else 0.5 * (a + b)
                if stable(mid):
                    a = mid
                else:
                    b = mid
            return float(0.5 * (a + b))
        prev = v
    return None


def _loop_factory(law: FeedbackLaw, A_c: np.ndarray, B_c: np.ndarray, C: np.ndarray, a1: float,
                  latency: Mapping[str, float]) -> Any:
    """Extra (2,) [s] -> (A, B, C) of the loop broken at the motors, each motor's command delayed by
    the rig's command delay plus its ``extra``.
    """
    mix = _mix(a1)
    B_m = B_c @ mix
    tau, d_c, d_m = (float(latency.get(k, 0.0)) for k in ("motor_tau", "command_delay", "measurement_delay"))

    def build(extra: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        plant = plant_model(A_c, B_m, C, law.Ts, tau, (d_c + extra[0], d_c + extra[1]), d_m)
        return loop_system(law, plant, mix=mix)

    return build


def _delay_margin_ms(build: Any, which: tuple[float, float]) -> float | None:
    """The smallest extra delay [ms] on the motors flagged in ``which`` (1 or 0) that destabilizes the loop."""
    I2 = np.eye(2)

    def stable_with(extra: float) -> bool:
        return perturbed_stable(*build((which[0] * extra, which[1] * extra)), I2)

    d = _scan(stable_with, 0.0, DELAY_SEARCH_MAX, 201, log=False, halvings=20)  # 5 ms / 2^20: 5 ns
    return None if d is None else 1e3 * d


def simultaneous_margins(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> dict[str, float | None]:
    """Gain and phase margins of the loop (A, B, C) for the same perturbation on both inputs, by eigenvalues:
    the factors (up and down, dB) and the smallest rotation e^(j theta) at which it loses stability.
    """
    I2 = np.eye(2)
    up = _scan(lambda k: perturbed_stable(A, B, C, k * I2), 1.0, 1e3, 400, log=True)
    down = _scan(lambda k: perturbed_stable(A, B, C, I2 / k), 1.0, 1e3, 400, log=True)
    gms = [20 * math.log10(k) for k in (up, down) if k is not None]
    theta = _scan(lambda th: perturbed_stable(A, B, C, np.exp(1j * th) * I2), 0.0, math.pi, 721, log=False)
    return {
        "gain_margin_db": min(gms) if gms else None,
        "gain_margin_up_db": None if up is None else 20 * math.log10(up),
        "gain_margin_down_db": None if down is None else -20 * math.log10(down),
        "phase_margin_deg": None if theta is None else math.degrees(theta),
    }


def margins(law: FeedbackLaw, A_c: np.ndarray, B_c: np.ndarray, C: np.ndarray, *, a1: float,
            latency: Mapping[str, float] | None = None, omega: np.ndarray | None = None,
            on_loop: Callable[[int], Any] | None = None) -> dict[str, dict[str, Any]]:
    """Per loop (:data:`LOOPS`), the margins of ``law`` flying the rig (A_c, B_c, C) with ``latency``.

    Args:
        law: The design's linear feedback law about hover.
        A_c: The rig's continuous hover model's state matrix (8, 8).
        B_c: Its input matrix (8, 2), from [T, M].
        C: Its output matrix (4, 8).
        a1: Mixer arm [m] (u = [f_l + f_r, a1 (f_r - f_l)]).
        latency: The rig's ``motor_tau``, ``command_delay``, ``measurement_delay`` [s] (none: the ideal rig).
        omega: Frequency grid [rad/s] (default :func:`~uavrig.margins.loop.frequency_grid`).
        on_loop: Called with each loop's index when it is done (a progress display).

    Returns:
        {loop: {gain_margin_db, phase_margin_deg, disk_margin, delay_margin_ms, ...}}. ``delay_margin_ms``
        is the smallest extra command delay that destabilizes the sampled loop (eigenvalues of the
        exact model with it); ``delay_margin_pm_ms`` (one motor) the classical phase margin over its
        crossover frequency. A margin never reached is None; an unstable nominal loop has ``stable:
        False`` and no margins.

    """
    import control

    lat = {k: float(v) for k, v in (latency or {}).items()}
    Ts = law.Ts
    omega = frequency_grid(Ts) if omega is None else omega
    build = _loop_factory(law, A_c, B_c, C, a1, lat)
    A, B, Cl = build()
    radius = closed_loop_radius(A, B, Cl, np.eye(2))
    if not radius < 1.0 - 1e-9:
        return {name: {**dict.fromkeys(MARGIN_KEYS), "stable": False, "spectral_radius": radius} for name in LOOPS}
    out: dict[str, dict[str, Any]] = {}
    for i, name in enumerate(LOOPS[:2]):
        m = loop_margins(*_siso(A, B, Cl, i), Ts, omega)
        m["delay_margin_pm_ms"] = m.pop("delay_margin_ms")
        m["delay_margin_ms"] = _delay_margin_ms(build, (1.0, 0.0) if i == 0 else (0.0, 1.0))
        out[name] = {**m, "stable": True, "spectral_radius": radius}
        if on_loop is not None:
            on_loop(i)
    both: dict[str, Any] = simultaneous_margins(A, B, Cl)
    both["delay_margin_ms"] = _delay_margin_ms(build, (1.0, 1.0))
    sys = control.ss(A, B, Cl, np.zeros((2, 2)), Ts)
    try:
        dm, dgm, dpm = control.disk_margins(sys, omega, skew=0.0)
        both.update(disk_margin=float(dm), disk_gain_margin_db=None if not np.isfinite(dgm) else float(dgm),
                    disk_phase_margin_deg=None if not np.isfinite(dpm) else float(dpm))
    except (ImportError, control.ControlMIMONotImplemented) as exc:  # the MIMO bound needs slycot
        both.update(disk_margin=None, disk_margin_note=f"not computed: {exc}")
    out[LOOPS[2]] = {**both, "stable": True, "spectral_radius": radius}
    if on_loop is not None:
        on_loop(2)
    return out


def nmpc_hover_gain(A_d: np.ndarray, B_d: np.ndarray, Q: np.ndarray, R: np.ndarray, N: int,
                    gamma: float) -> np.ndarray:
    """The unconstrained first-stage feedback gain K (2, 8) of a finite-horizon LQ problem:
    sum_{k<N} x'Qx + u'Ru + gamma x_N' Q x_N on x+ = A_d x + B_d u (the Riccati recursion from P_N).
    """
    P = gamma * Q
    K = np.zeros((B_d.shape[1], A_d.shape[0]))
    for _ in range(N):
        S = R + B_d.T @ P @ B_d
        K = np.linalg.solve(S, B_d.T @ P @ A_d)
        P = Q + A_d.T @ P @ (A_d - B_d @ K)
        P = 0.5 * (P + P.T)
    return K


def state_feedback_law(A_d: np.ndarray, B_d: np.ndarray, C: np.ndarray, K: np.ndarray, L: np.ndarray,
                       Ts: float, *, current: bool = True) -> FeedbackLaw:
    """A :class:`FeedbackLaw` for a state feedback K (2, 8) on a Kalman estimate (predictor gain L (8, 4);
    ``current``: feedback on the filtered estimate x_k|k), no integrators (the NMPC at hover).
    """
    M = np.linalg.solve(A_d, L) if current else np.zeros_like(L)
    return FeedbackLaw(Phi=A_d, G=B_d, C=C, K=K, L=L, M=M, n_int=0, Ts=Ts)


__all__ = ["DELAY_SEARCH_MAX", "LOOPS", "MARGIN_KEYS", "margins", "nmpc_hover_gain", "simultaneous_margins",
           "state_feedback_law"]

