"""The rig's discrete hover model with its latency: motor lag, command delay, measurement delay.

:func:`latency_model` is exact at the samples for the linear model:

- a first-order **motor lag** tau per motor: two more states, the thrust and moment the motors give
  (the mixer is linear and both motors share tau, so the lag acts on T and M alike);
- a **command delay** d_c: the command sent at t_k reaches the motors at t_k + d_c. Over one sample
  the motors see up to two commands; integrating the model exactly over the pieces between the
  switching instants (the modified z-transform) gives the fraction of a sample, and each whole
  sample the command is late adds a stored past command (two states);
- a **measurement delay** d_m: y_k = C x(t_k - d_m). For a linear model a delay at the output is the
  same as one at the input, so the model's state is taken at the measuring instants t_k - d_m: the
  measured y_k is then its exact output (no extra states), and the command's delay as seen from
  those instants is d_c + d_m. The present state follows from that state through the commands in
  flight (:attr:`LatencyModel.P_now`).

Used by the linear designs' ``latency`` setting (``controllers/_linear_latency.py``) and by the
margins (:mod:`uavrig.margins`); docs/robust.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Keys of a ``latency`` mapping, in the scenario's words (``actuators.motor_tau``, ``timing.*``).
LATENCY_KEYS: tuple[str, ...] = ("motor_tau", "command_delay", "measurement_delay")
LATENCY_MAX = 1.0  # [s] the largest value accepted for each (the scenario accepts at most 1-2 s too)


@dataclass(frozen=True)
class Latency:
    """The latency a design is made for: motor time constant, command and measurement delay [s]."""

    motor_tau: float = 0.0
    command_delay: float = 0.0
    measurement_delay: float = 0.0

    @property
    def total(self) -> float:
        """motor_tau + command_delay + measurement_delay [s] (the sweeps' "total latency")."""
        return self.motor_tau + self.command_delay + self.measurement_delay

    def as_dict(self) -> dict[str, float]:
        """The three values by their setting keys."""
        return {k: float(getattr(self, k)) for k in LATENCY_KEYS}


def _propagate(A: np.ndarray, B: np.ndarray, Ts: float, d_c: float | tuple[float, ...], t0: float, t1: float
               ) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """The exact map x(t_k + t0) -> x(t_k + t1) of x' = A x + B u under delayed commands.

    The command u_{k-i} sent at t_{k-i} acts from t_{k-i} + d_c until the next one arrives (``d_c``:
    one delay for every input, or one per input). Returns Phi (n, n) and {i: G_i (n, m)} with
    x(t_k + t1) = Phi x(t_k + t0) + sum_i G_i u_{k-i}.
    """
    import scipy.linalg  # here: the model module stays cheap to import

    n, m = B.shape
    delays = np.broadcast_to(np.asarray(d_c, dtype=float), (m,))
    cuts = {t0, t1}
    for d in set(delays.tolist()):
        j_lo, j_hi = math.floor((t0 - d) / Ts) - 1, math.ceil((t1 - d) / Ts) + 1
        cuts |= {j * Ts + d for j in range(j_lo, j_hi + 1) if t0 < j * Ts + d < t1}
    cuts_s = sorted(cuts)
    Phi = np.eye(n)
    G: dict[int, np.ndarray] = {}
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    for a, b in zip(cuts_s[:-1], cuts_s[1:], strict=True):
        h = b - a
        if h <= 1e-12 * Ts:
            continue
        E = scipy.linalg.expm(big * h)
        Ph, Gh = E[:n, :n], E[:n, n:]
        Phi = Ph @ Phi
        G = {j: Ph @ g for j, g in G.items()}
        for c in range(m):
            i = math.ceil((delays[c] - 0.5 * (a + b)) / Ts)  # the command acting at the piece's middle
            G.setdefault(i, np.zeros((n, m)))[:, c] += Gh[:, c]
    return Phi, G


@dataclass(frozen=True)
class LatencyModel:
    """The discrete design model with latency (see the module docstring).

    Attributes:
        latency: What it is made for.
        Phi: (n_xi, n_xi) transition of xi = [x (8); motor thrust and moment (2, with a lag)] between
            measuring instants.
        G: (n_xi, 2 (N + 1)) [G_0, G_1, ..., G_N]: xi_{k+1} = Phi xi_k + sum_i G_i u_{k-i}.
        C: (4, n_xi) output of xi (y_k = C xi_k).
        n_motor: 2 with a motor lag, else 0. n_past: N, the past commands kept (2 states each).
        A_z, B_z, C_z: the whole model, z = [xi; u_{k-1}; ...; u_{k-N}]: z+ = A_z z + B_z u, y = C_z z.
        P_now: (8, n_z) the present state x(t_k) = P_now z_k (the estimate moved through the commands
            in flight).

    """

    latency: Latency
    Ts: float
    Phi: np.ndarray
    G: np.ndarray
    C: np.ndarray
    n_motor: int
    n_past: int
    A_z: np.ndarray
    B_z: np.ndarray
    C_z: np.ndarray
    P_now: np.ndarray

    @property
    def n_xi(self) -> int:
        """Estimated states: 8 plus the motor states."""
        return self.Phi.shape[0]

    @property
    def n_z(self) -> int:
        """States of the whole model (estimated plus stored commands)."""
        return self.A_z.shape[0]


def latency_model(A_c: np.ndarray, B_c: np.ndarray, C: np.ndarray, Ts: float, latency: Latency,
                  command_delays: tuple[float, ...] | None = None, *, present: bool = True) -> LatencyModel:
    """The design model of the rig with ``latency`` (module docstring), from the continuous hover model.

    Args:
        A_c: Continuous state matrix (8, 8).
        B_c: Continuous input matrix (8, 2) (from the motor commands instead: B_c times the mixer).
        C: Output matrix (4, 8).
        Ts: Sample period [s].
        latency: Motor lag and delays.
        command_delays: One command delay per input instead of ``latency.command_delay`` (the
            margins' extra delay on one motor).
        present: Also compute ``P_now`` (False leaves it zero: a model for the loop's dynamics alone).

    """
    A_c, B_c, C = (np.asarray(a, dtype=float) for a in (A_c, B_c, C))
    n, m = B_c.shape
    tau = float(latency.motor_tau)
    if tau > 0:  # [x; w], w' = (u - w) / tau, x' = A x + B w
        A = np.block([[A_c, B_c], [np.zeros((m, n)), -np.eye(m) / tau]])
        B = np.vstack([np.zeros((n, m)), np.eye(m) / tau])
        n_motor = m
    else:
        A, B, n_motor = A_c, B_c, 0
    n_xi = n + n_motor
    d_m = float(latency.measurement_delay)
    d_c: float | tuple[float, ...] = (float(latency.command_delay) if command_delays is None
                                      else tuple(float(v) for v in command_delays))
    Phi, Gd = _propagate(A, B, Ts, d_c, -d_m, Ts - d_m)
    N = max([i for i, g in Gd.items() if np.any(g)] + [0])
    G = np.hstack([Gd.get(i, np.zeros((n_xi, m))) for i in range(N + 1)])
    n_z = n_xi + m * N
    A_z = np.zeros((n_z, n_z))
    B_z = np.zeros((n_z, m))
    A_z[:n_xi, :n_xi] = Phi
    A_z[:n_xi, n_xi:] = G[:, m:]
    B_z[:n_xi] = G[:, :m]
    if N:
        B_z[n_xi:n_xi + m] = np.eye(m)
        for i in range(1, N):
            A_z[n_xi + m * i:n_xi + m * (i + 1), n_xi + m * (i - 1):n_xi + m * i] = np.eye(m)
    C_xi = np.hstack([C, np.zeros((C.shape[0], n_motor))])
    C_z = np.hstack([C_xi, np.zeros((C.shape[0], m * N))])
    P_now = np.zeros((n, n_z))
    if not present:
        return LatencyModel(latency=latency, Ts=float(Ts), Phi=Phi, G=G, C=C_xi, n_motor=n_motor, n_past=N,
                            A_z=A_z, B_z=B_z, C_z=C_z, P_now=P_now)
    Phi_now, G_now = _propagate(A, B, Ts, d_c, -d_m, 0.0)
    if any(i == 0 or i > N for i, g in G_now.items() if np.any(g)):
        raise AssertionError("the present state depends on a command not in flight")  # cannot happen
    P_now[:, :n_xi] = Phi_now[:n]
    for i, g in G_now.items():
        if i >= 1:
            P_now[:, n_xi + m * (i - 1):n_xi + m * i] = g[:n]
    return LatencyModel(latency=latency, Ts=float(Ts), Phi=Phi, G=G, C=C_xi, n_motor=n_motor, n_past=N,
                        A_z=A_z, B_z=B_z, C_z=C_z, P_now=P_now)



__all__ = ["LATENCY_KEYS", "LATENCY_MAX", "Latency", "LatencyModel", "latency_model"]
