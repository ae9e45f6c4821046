"""The NMPC's model of the real rig: motor lag, delays, input disturbances and a motor-rate penalty.

Each piece is a setting of the NMPC (off by default: the OCP and the EKF of eq. 65 then stay exactly
as they were); docs/nmpc.md ("Offset-free NMPC on a late rig") gives the reasons and the measurements.

* **Motor lag** (``latency.motor_tau`` tau > 0): each motor's thrust follows its command through a first-order
  lag. The lag is linear and the same for both motors, so it commutes with the mixer: the model keeps
  the lagged input ``m = [T, M]`` as two states, and within a sample of held command c it is exactly
  m(t) = c + (m_0 - c) exp(-t / tau). The RK4 steps evaluate the input at their stage times by that
  formula (no stiff state for the integrator), and m at the sample's end exactly.
* **Delays** (``latency.command_delay`` d_c, ``latency.measurement_delay`` d_m): for a time-invariant
  plant, a measurement d_m late and a command d_c late are the same loop as a state z(t) = x(t - d_m)
  measured at once and driven by the command D = d_c + d_m late. The EKF estimates z at the sample
  (its prediction applies, over each sample, the commands that reach the plant in it: they stay in
  its state as the commands in flight, with no uncertainty), and the OCP starts from z(t_k + D),
  predicted through the commands already sent: its first decision is the first command the plant
  has not yet received. A fraction of a sample is integrated as a shorter RK4 interval, so any D is
  exact to the integrator.
* **Input disturbances** (``offset_free``): d = [d_T, d_M] added to the lagged input, a random walk
  in the EKF; the OCP predicts with the estimate and its input cost is taken about the steady-state
  target u_s = [(m1 + m2 + m3) g - d_T, -d_M] that holds the rig at rest at the reference under d.
* **Motor-rate penalty** (``rate_weight`` W): sum_k (u_k - u_{k-1})' W (u_k - u_{k-1}) over the
  horizon, u_{-1} the last command sent: the previous command is a state of the OCP.

State layouts: the OCP's x_o = [x (8), m (2, with the lag), c (2, with the rate penalty)], the
EKF's x_e = [x (8), m (2, with the lag), d (2, offset-free), the commands in flight (2 each, the latest
first)].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from uavrig import validate
from uavrig.coords import NX
from uavrig.model.equations import rk4_variational

#: Inputs per stage ([T, M] and the decision v).
NU = 2
#: Bound on the auxiliary OCP states (lagged input, previous command): far outside any input they hold.
AUX_BOUND = 1e3


@dataclass(frozen=True, kw_only=True)
class Latency:
    """The rig's latency the NMPC designs for (the ``latency`` setting group); 0 = none.

    Attributes:
        motor_tau: Each motor's first-order time constant [s].
        command_delay: Transport delay from the command to the motors [s].
        measurement_delay: Age of each measurement when it arrives [s].

    """

    motor_tau: float = validate.setting(0.0, validate.Number(lo=0, hi=1.0, what="s"))
    command_delay: float = validate.setting(0.0, validate.Number(lo=0, hi=1.0, what="s"))
    measurement_delay: float = validate.setting(0.0, validate.Number(lo=0, hi=1.0, what="s"))

    def __post_init__(self) -> None:
        validate.check_fields(self, owner="nmpc: latency")


@dataclass(frozen=True)
class Augmentation:
    """What the model adds to eq. 65's (module doc); built from the NMPC's settings.

    Attributes:
        latency: The declared lag and delays.
        offset_free: Input disturbance states and the steady-state target.
        rate_weight: Diagonal W (2,) of the motor-rate penalty on [T, M] per sample; zeros = off.
        Ts: Sample period [s].

    """

    latency: Latency
    offset_free: bool
    rate_weight: tuple[float, float]
    Ts: float

    @property
    def active(self) -> bool:
        """Whether anything is added (False: the thesis's OCP and EKF, unchanged)."""
        lat = self.latency
        return bool(lat.motor_tau > 0 or self.total_delay > 0 or self.offset_free or self.has_rate)

    @property
    def has_rate(self) -> bool:
        """Whether the motor-rate penalty is on."""
        return any(w > 0 for w in self.rate_weight)

    @property
    def total_delay(self) -> float:
        """D = command delay + measurement delay [s]."""
        return self.latency.command_delay + self.latency.measurement_delay

    @property
    def na(self) -> int:
        """Lag states (2 with a motor lag, else 0)."""
        return NU if self.latency.motor_tau > 0 else 0

    @property
    def nd(self) -> int:
        """Disturbance states (2 offset-free, else 0)."""
        return NU if self.offset_free else 0

    @property
    def nr(self) -> int:
        """Previous-command states of the OCP (2 with the rate penalty, else 0)."""
        return NU if self.has_rate else 0

    def delay_split(self) -> tuple[int, float]:
        """(whole samples n, fraction f [s]) with D = n Ts + f, 0 <= f < Ts (f below 1 ns counts as 0)."""
        D, Ts = self.total_delay, self.Ts
        n = int(math.floor(D / Ts + 1e-9))
        f = D - n * Ts
        if abs(f) < 1e-9:
            f = 0.0
        return n, f

    @property
    def in_flight(self) -> int:
        """Commands sent whose effect on z is still to come: ceil(D / Ts)."""
        n, f = self.delay_split()
        return n + (1 if f > 0 else 0)

    @property
    def nbuf(self) -> int:
        """Commands kept in the EKF's state: those in flight, at least the last one with the rate penalty."""
        return max(self.in_flight, 1 if self.has_rate else 0)

    @property
    def nx_ocp(self) -> int:
        """The OCP's state dimension."""
        return NX + self.na + self.nr

    @property
    def nx_ekf(self) -> int:
        """The EKF's state dimension."""
        return NX + self.na + self.nd + NU * self.nbuf

    # ----- the model's pieces (CasADi SX) -----
    def flow(self, Jf: ca.Function, n_p: int, duration: float, steps: int) -> ca.Function:
        """``Phi(x[8], m[2], c[2], d[2][, p]) -> (x', m', J[10, 14])`` over ``duration`` with command c held.

        The input is u(t) = c + (m - c) exp(-t / tau) + d (u = c + d without a lag), integrated by
        ``steps`` RK4 steps; J = d[x', m'] / d[x, m, c, d] from the scheme's variational equations (as
        :func:`uavrig.nmpc.ocp.stage_function`), with ``Jf`` the model's Jacobian
        (:func:`uavrig.nmpc.ocp.model_jacobian`), taking the parameter vector (``n_p`` entries) when ``n_p`` > 0.
        """
        pin = [ca.SX.sym("p", n_p)] if n_p else []
        tau = self.latency.motor_tau
        x, m, c, d = (ca.SX.sym(n, k) for n, k in (("x", NX), ("m", NU), ("c", NU), ("d", NU)))
        nth = NX + 3 * NU
        I2 = ca.DM.eye(NU)

        def lag(t: float) -> float:
            return math.exp(-t / tau) if tau > 0 else 0.0

        def u_at(t: float) -> tuple[Any, Any]:
            e = lag(t)
            u = c + (m - c) * e + d
            E = ca.horzcat(ca.DM(NU, NX), e * I2, (1.0 - e) * I2, I2)  # du / d[x, m, c, d]
            return u, E

        h = duration / steps
        xk, S = x, ca.horzcat(ca.DM.eye(NX), ca.DM(NX, nth - NX))
        for j in range(steps):
            t0 = j * h
            stages = (u_at(t0), u_at(t0 + h / 2), u_at(t0 + h))
            xk, S = rk4_variational(lambda xx, uu: Jf(xx, uu, *pin), xk, S, h, stages)
        e = lag(duration)
        m_next = c + (m - c) * e
        Jm = ca.horzcat(ca.DM(NU, NX), e * I2, (1.0 - e) * I2, ca.DM(NU, NU))
        J = ca.vertcat(S, Jm)
        return ca.Function("Phi", [x, m, c, d, *pin], [xk, m_next, J])

    def ocp_stage(self, Jf: ca.Function, pin: list[Any], substeps: int, G: Any) -> ca.Function:
        """``FJ(x_o, v, d[, p]) -> (x_o', J[nx_o, nx_o + 2])``: the OCP's stage and its Jacobian."""
        na, nr, nxo = self.na, self.nr, self.nx_ocp
        xo, v, d = ca.SX.sym("xo", nxo), ca.SX.sym("v", NU), ca.SX.sym("d", NU)
        Gm = G if isinstance(G, ca.SX) else ca.DM(G)
        phi = self.flow(Jf, _np(pin), self.Ts, substeps)
        c = ca.mtimes(Gm, v)
        m = xo[NX : NX + na] if na else ca.SX.zeros(NU)
        x_next, m_next, J = phi(xo[:NX], m, c, d, *pin)
        # J's columns [x (8), m (2), c (2), d (2)] -> the stage's [x_o, v]; its rows [x' (8), m' (2)]
        cols = [J[:, :NX]] + ([J[:, NX : NX + NU]] if na else []) + ([ca.SX(NX + NU, nr)] if nr else [])
        cols.append(ca.mtimes(J[:, NX + NU : NX + 2 * NU], Gm))
        Jo = ca.horzcat(*cols)[: NX + na, :]
        rows = [x_next] + ([m_next] if na else [])
        if nr:
            Jo = ca.vertcat(Jo, ca.horzcat(ca.SX(nr, nxo), Gm))
            rows.append(c)
        return ca.Function("FJo", [xo, v, d, *pin], [ca.vertcat(*rows), Jo])

    def initial_state(self, Jf: ca.Function, pin: list[Any], substeps: int) -> ca.Function:
        """``x0(x_e[, p]) -> x_o``: the OCP's first state, predicted through the commands in flight.

        From the EKF's z(t_k): first the fraction f with the oldest command in flight, then a whole
        sample with each later one, giving z(t_k + D) and the lagged input then; the previous command
        (rate penalty) is the latest sent.
        """
        na, nd, nb = self.na, self.nd, self.nbuf
        xe = ca.SX.sym("xe", self.nx_ekf)
        x = xe[:NX]
        m = xe[NX : NX + na] if na else ca.DM.zeros(NU)
        d = xe[NX + na : NX + na + nd] if nd else ca.DM.zeros(NU)
        buf0 = NX + na + nd
        cmds = [xe[buf0 + NU * i : buf0 + NU * (i + 1)] for i in range(nb)]  # latest first
        n, f = self.delay_split()
        seq: list[tuple[float, Any]] = []
        k = self.in_flight
        if f > 0:
            seq.append((f, cmds[k - 1]))
            k -= 1
        for i in range(k - 1, -1, -1):
            seq.append((self.Ts, cmds[i]))
        for duration, c in seq:
            steps = max(1, math.ceil(substeps * duration / self.Ts - 1e-9))
            x, m, _ = self.flow(Jf, _np(pin), duration, steps)(x, m, c, d, *pin)
        out = [x] + ([m] if na else []) + ([cmds[0]] if self.nr else [])
        return ca.Function("uavrig_nmpc_x0", [xe, *pin], [ca.vertcat(*out)])

    def ekf_predict(self, Jf: ca.Function, pin: list[Any], substeps: int, Q: np.ndarray) -> ca.Function:
        """``predict(x_e, P, u[, p]) -> (x_e', P')``: one sample of the EKF's model with the command u sent now.

        Over the sample, z is driven first (for f) by the oldest command in flight, then by the next one
        (or by u when only one is in flight); the commands in flight shift by one with u the latest.
        A_k = dx_e'/dx_e is composed from the flows' Jacobians; P' = A P A' + Q.
        """
        na, nd, nb, nxe = self.na, self.nd, self.nbuf, self.nx_ekf
        xe, u = ca.SX.sym("xe", nxe), ca.SX.sym("u", NU)
        P = ca.SX.sym("P", nxe, nxe)
        I = ca.SX.eye(nxe)
        x = xe[:NX]
        Sx = I[:NX, :]
        if na:
            m, Sm = xe[NX : NX + na], I[NX : NX + na, :]
        else:
            m, Sm = ca.SX.zeros(NU), ca.SX(NU, nxe)
        if nd:
            d, Sd = xe[NX + na : NX + na + nd], I[NX + na : NX + na + nd, :]
        else:
            d, Sd = ca.SX.zeros(NU), ca.SX(NU, nxe)
        buf0 = NX + na + nd
        # each command as (expression, its sensitivity row block, d/d u)
        cmds = [(xe[buf0 + NU * i : buf0 + NU * (i + 1)], I[buf0 + NU * i : buf0 + NU * (i + 1), :], ca.SX(NU, NU))
                for i in range(nb)]
        new = (u, ca.SX(NU, nxe), ca.SX.eye(NU))
        n, f = self.delay_split()
        k = self.in_flight
        seq: list[tuple[float, Any]] = []
        if k == 0:
            seq.append((self.Ts, new))
        elif f > 0:
            seq.append((f, cmds[k - 1]))
            seq.append((self.Ts - f, cmds[k - 2] if k >= 2 else new))
        else:
            seq.append((self.Ts, cmds[k - 1]))
        for duration, (c, Sc, _) in seq:
            steps = max(1, math.ceil(substeps * duration / self.Ts - 1e-9))
            x, m, J = self.flow(Jf, _np(pin), duration, steps)(x, m, c, d, *pin)
            S_all = ca.vertcat(Sx, Sm, Sc, Sd)
            S_new = ca.mtimes(J, S_all)
            Sx, Sm = S_new[:NX, :], S_new[NX:, :] if na else ca.SX(NU, nxe)
        rows = [x]
        Arows = [Sx]
        if na:
            rows.append(m)
            Arows.append(Sm)
        if nd:
            rows.append(d)
            Arows.append(I[NX + na : NX + na + nd, :])
        if nb:
            shifted = [new] + cmds[: nb - 1]
            for c, Sc, _ in shifted:
                rows.append(c)
                Arows.append(Sc)
        A = ca.vertcat(*Arows)
        x_next = ca.vertcat(*rows)
        P_next = ca.mtimes([A, P, A.T]) + ca.DM(Q)
        return ca.Function("uavrig_ekf_predict", [xe, P, u, *pin], [x_next, P_next],
                           ["x", "P", "u", *["p"] * len(pin)], ["x_p", "P_p"])

    def target(self, params: Any, d: Any) -> Any:
        """The steady-state input u_s = [(m1 + m2 + m3) g - d_T, -d_M] (2,) holding the rig at rest under d."""
        W = params.m123 * params.g
        if d is None:
            return ca.vertcat(W, 0.0)
        return ca.vertcat(W - d[0], -d[1])


def _np(pin: list[Any]) -> int:
    """Entries of the parameter vector among the extra inputs ``pin`` (0 without)."""
    return int(pin[0].shape[0]) if pin else 0


#: The disturbance models the detectability analysis compares: name -> (where it enters, its entries).
DISTURBANCE_MODELS: dict[str, tuple[str, tuple[int, ...]]] = {
    "input [T, M]": ("input", (0, 1)),
    "output [x, y]": ("output", (0, 1)),
    "input [T, M] + output [x, y]": ("both", (0, 1)),
    "generalized forces [x, y, theta, phi]": ("forces", (0, 1, 2, 3)),
}


def detectability(params: Any, Ts: float) -> dict[str, dict[str, int | bool]]:
    """Whether each candidate of :data:`DISTURBANCE_MODELS` is detectable with the rig's outputs at hover.

    For the model x+ = A x + B u + B_d d, d+ = d, y = C x + C_d d (A, B, B_d the zero-order-hold
    discretization over Ts of the analytic model linearized at hover, C = [I 0]), the augmented pair
    is detectable exactly when (A, C) is and rank [[A - I, B_d], [C, C_d]] = n_x + n_d (Pannocchia and
    Rawlings, "Disturbance models for offset-free model-predictive control", AIChE J. 2003). A
    generalized force on a coordinate enters as M(0)^-1 on its acceleration. Returns per candidate
    ``rank``, ``needed`` and ``detectable``.
    """
    from scipy.linalg import expm  # noqa: PLC0415 - only this analysis needs scipy here

    from uavrig.model.equations import jacobians, terms  # noqa: PLC0415

    Ac, Bc = jacobians(params)
    Mq = terms(np.zeros(4), np.zeros(4), params)[0]
    Bf_c = np.vstack([np.zeros((4, 4)), np.linalg.inv(Mq)])
    nb = Bc.shape[1] + Bf_c.shape[1]
    Z = expm(np.block([[Ac, Bc, Bf_c], [np.zeros((nb, NX + nb))]]) * Ts)
    A, B, Bf = Z[:NX, :NX], Z[:NX, NX : NX + 2], Z[:NX, NX + 2 :]
    C = np.hstack([np.eye(4), np.zeros((4, NX - 4))])
    out: dict[str, dict[str, int | bool]] = {}
    for name, (kind, idx) in DISTURBANCE_MODELS.items():
        if kind == "input":
            Bd, Cd = B[:, list(idx)], np.zeros((4, len(idx)))
        elif kind == "output":
            Bd, Cd = np.zeros((NX, len(idx))), np.eye(4)[:, list(idx)]
        elif kind == "both":
            Bd = np.hstack([B[:, list(idx)], np.zeros((NX, 2))])
            Cd = np.hstack([np.zeros((4, 2)), np.eye(4)[:, list(idx)]])
        else:
            Bd, Cd = Bf[:, list(idx)], np.zeros((4, len(idx)))
        nd = Bd.shape[1]
        Mtest = np.block([[A - np.eye(NX), Bd], [C, Cd]])
        rank = int(np.linalg.matrix_rank(Mtest, tol=1e-9 * max(1.0, np.abs(Mtest).max())))
        out[name] = {"rank": rank, "needed": NX + nd, "detectable": rank == NX + nd}
    return out
