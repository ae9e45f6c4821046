"""The analytic model of the rig: the Lagrangian equations of motion, written once.

    M(q) qdd + D qd + h(q, qd) + Q(q) = L(q) u

with q = [x, y, theta, phi] (phi absolute), u = [T, M]. ``D`` holds the viscous damping (its
pendulum part depends on ``Params.phi_damping``), ``h`` the centrifugal terms (the thesis's
gyroscopic matrix G(q, qd) times qd), ``Q`` gravity and ``L`` the input matrix. The derivation is in
``docs/model.md``.

The same code runs on numpy arrays (:func:`f`, :func:`terms`) and on CasADi symbols
(:func:`casadi_f`): the expressions are written once against a tiny backend namespace.

The thesis's printed model is a variant of the same expressions, not a copy: each printed error is a
named term (``Params.errata``, :data:`uavrig.params.MODEL_ERRATA`) that replaces the correct one where
it occurs. With no errata (the default) the expressions are the correct ones, operation for operation.
The Appendix A model (``uavrig.params.APPENDIX_A_ERRATA``) with the ``thesis-design`` parameters gives
the thesis's Appendix B to every printed digit (docs/thesis.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import casadi as ca
import numpy as np

from uavrig.params import Params


@dataclass(frozen=True)
class _Backend:
    sin: Any
    cos: Any
    matrix: Any  # rows (list of lists) -> matrix
    vector: Any  # list -> column vector
    solve: Any  # (A, b) -> A^-1 b
    mv: Any  # (A, v) -> A v
    concat: Any  # (a, b) -> [a; b]


_NUMPY = _Backend(
    sin=np.sin,
    cos=np.cos,
    matrix=lambda rows: np.array(rows, dtype=float),
    vector=lambda items: np.array(items, dtype=float),
    solve=np.linalg.solve,
    mv=lambda A, v: A @ v,
    concat=lambda a, c: np.concatenate([a, c]),
)
_CASADI = _Backend(
    sin=ca.sin,
    cos=ca.cos,
    matrix=lambda rows: ca.vertcat(*[ca.horzcat(*r) for r in rows]),
    vector=lambda items: ca.vertcat(*items),
    solve=ca.solve,
    mv=ca.mtimes,
    concat=ca.vertcat,
)


class ParamsView:
    """A stand-in for :class:`~uavrig.params.Params` with some entries replaced, e.g. by CasADi symbols.

    The model's expressions read the parameters as attributes, so they build on this object
    unchanged: a symbolic entry then stays an input of the expression instead of a constant in it.

    Args:
        base: The parameters every entry not in ``values`` is taken from.
        values: Entry name -> its replacement (a number or a CasADi expression).

    """

    def __init__(self, base: Params, values: Mapping[str, Any]) -> None:
        for f in fields(base):
            setattr(self, f.name, values.get(f.name, getattr(base, f.name)))

    @property
    def m123(self) -> Any:
        """Mass carried by the vertical slide, m1 + m2 + m3 [kg]."""
        return self.m1 + self.m2 + self.m3


def damping_matrix(p: Params) -> np.ndarray:
    """Constant viscous damping matrix D (4, 4) acting on qd = [xd, yd, thetad, phid].

    With ``phi_damping == "relative"`` the pendulum bearing torque c_phi (phid - thetad) acts on the
    pendulum and its reaction on the quadrotor (Rayleigh term 1/2 c_phi (phid - thetad)^2); with
    ``"absolute"`` it is c_phi phid on the pendulum alone (thesis eq. 5).
    """
    D = np.zeros((4, 4))
    for (i, j), value in damping_entries(p).items():
        D[i, j] = value
    return D


def casadi_damping(p: Any) -> ca.SX:
    """:func:`damping_matrix` as a sparse CasADi matrix, for parameters whose entries may be CasADi symbols."""
    D = ca.SX(4, 4)
    for (i, j), value in damping_entries(p).items():
        D[i, j] = value
    return D


def damping_entries(p: Any) -> dict[tuple[int, int], Any]:
    """The entries of :func:`damping_matrix` that are not zero by structure, by (row, column).

    ``p`` is anything with Params' damping attributes: numbers, or CasADi symbols (a symbolic model
    builds its sparse D from these).
    """
    c = p.c_phi
    D = {(0, 0): p.c_x, (1, 1): p.c_y, (2, 2): p.c_theta}
    if p.phi_damping == "relative":
        D[2, 2] = p.c_theta + c
        D[2, 3] = D[3, 2] = 0.0 - c
    D[3, 3] = 0.0 + c
    return D


def _terms(q: Any, qd: Any, p: Params, b: _Backend) -> tuple[Any, Any, Any, Any]:
    """M (4, 4), h (4,), Q (4,), L (4, 2) at q, qd on backend b (with the errata ``p.errata`` switched on)."""
    _, _, th, ph = q[0], q[1], q[2], q[3]
    thd, phd = qd[2], qd[3]
    errata = p.errata
    k = p.a2 * p.m2 + p.a3 * p.m1
    m123 = p.m123
    J2 = p.I_S2 + p.a2**2 * p.m2 + p.a3**2 * p.m1
    J1 = p.I_S1 + p.l**2 * p.m1
    lm = p.l * p.m1
    alm = p.a3 * p.l * p.m1
    s, c = b.sin(th), b.cos(th)
    sp, cp = b.sin(ph), b.cos(ph)
    sd, cd = b.sin(th - ph), b.cos(th - ph)
    M = b.matrix(
        [
            [m123 + p.m4, 0.0, k * c, lm * cp],
            [0.0, m123, k * s, lm * sp],
            [k * c, k * s, J2, alm * cd],
            [lm * cp, lm * sp, alm * cd, J1],
        ]
    )
    # The centrifugal terms row by row; each printed error replaces its correct term.
    h_x = -k * thd**2 * s - lm * phd**2 * sp
    h_y = k * thd**2 * c + lm * phd**2 * cp
    if "eq8-x" in errata or "appA-G14" in errata:
        k_x = p.a2 * p.m2 - p.a3 * p.m1 if "eq8-x" in errata else k
        h_x = -k_x * thd**2 * s + (1.0 if "appA-G14" in errata else -1.0) * lm * phd**2 * sp
    if "eq8-y" in errata:
        h_y = p.a2 * p.m2 * p.a3 * p.m1 * thd**2 * c + lm * phd**2 * cp
    h = b.vector([h_x, h_y, alm * phd**2 * sd, -alm * thd**2 * sd])
    if "eq7-kinetic" in errata:  # kinetic energy twice as large: so are M and the centrifugal terms from it
        M, h = 2.0 * M, 2.0 * h
    Q_th = k * p.g * s if "appA-Q3" not in errata else p.g * s * (p.a2 * p.m1 + p.a3 * p.m2)
    Q_ph = p.g * lm * sp if "appA-Q4" not in errata else p.g * p.l * p.m2 * sp
    Q = b.vector([0.0, m123 * p.g, Q_th, Q_ph])
    if "sec2.3-forces" in errata:
        L = b.matrix([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    else:
        L = b.matrix([[-s, 0.0], [c, 0.0], [0.0, 1.0], [0.0, 0.0]])
    return M, h, Q, L


def casadi_terms(q: ca.SX, qd: ca.SX, p: Params) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Symbolic M(q) (4, 4), h(q, qd) (4,), Q(q) (4,), L(q) (4, 2) (CasADi SX): the terms of :func:`casadi_f`."""
    return _terms(q, qd, p, _CASADI)


def terms(q: np.ndarray, qd: np.ndarray, p: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Numeric M(q) (4, 4), centrifugal h(q, qd) (4,), gravity Q(q) (4,), input matrix L(q) (4, 2)."""
    return _terms(np.asarray(q, float), np.asarray(qd, float), p, _NUMPY)


def gyroscopic_matrix(q: np.ndarray, qd: np.ndarray, p: Params) -> np.ndarray:
    """The thesis's gyroscopic matrix G(q, qd) (4, 4) with G qd = h (corrected Appendix A)."""
    _, _, th, ph = q
    thd, phd = qd[2], qd[3]
    k = p.a2 * p.m2 + p.a3 * p.m1
    lm, alm = p.l * p.m1, p.a3 * p.l * p.m1
    return np.array(
        [
            [0, 0, -k * thd * np.sin(th), -lm * phd * np.sin(ph)],
            [0, 0, k * thd * np.cos(th), lm * phd * np.cos(ph)],
            [0, 0, 0, alm * phd * np.sin(th - ph)],
            [0, 0, -alm * thd * np.sin(th - ph), 0],
        ]
    )


def _f(x: Any, u: Any, p: Params, b: _Backend, D: Any, load_force: Any = None) -> Any:
    q, qd = x[0:4], x[4:8]
    M, h, Q, L = _terms(q, qd, p, b)
    rhs = b.mv(L, u) - b.mv(D, qd) - h - Q
    if load_force is not None:
        rhs = rhs + b.mv(load_force_matrix(q, p, b), load_force)
    qdd = b.solve(M, rhs)
    return b.concat(qd, qdd)


def load_force_matrix(q: Any, p: Params, b: _Backend = _NUMPY) -> Any:
    """J' (4, 2): the generalized forces of a force [F_x, F_z] (up) on the load's centre of mass.

    The transpose of the load position's Jacobian d(x + a3 sin th + l sin phi, y - a3 cos th - l cos phi) / dq.
    """
    th, ph = q[2], q[3]
    return b.matrix([[1.0, 0.0], [0.0, 1.0], [p.a3 * b.cos(th), p.a3 * b.sin(th)], [p.l * b.cos(ph), p.l * b.sin(ph)]])


def f(x: np.ndarray, u: np.ndarray, p: Params) -> np.ndarray:
    """State derivative xdot (8,) of the analytic model at state x (8,) and input u = [T, M] (2,)."""
    return _f(np.asarray(x, float), np.asarray(u, float), p, _NUMPY, damping_matrix(p))


def casadi_xdot(x: ca.SX, u: ca.SX, p: Any, D: Any) -> ca.SX:
    """State derivative xdot (8,) as a CasADi expression of x (8,) and u (2,), with the damping matrix D.

    ``p`` may hold CasADi symbols (a parametric model) with D from :func:`casadi_damping`; the caller
    builds D once for all the expressions that share it.
    """
    return _f(x, u, p, _CASADI, D)


def casadi_f(p: Params, *, name: str = "f") -> ca.Function:
    """CasADi Function ``f(x[8], u[2]) -> xdot[8]`` of the analytic model (SX graph)."""
    x = ca.SX.sym("x", 8)
    u = ca.SX.sym("u", 2)
    xdot = casadi_xdot(x, u, p, ca.DM(damping_matrix(p)))
    return ca.Function(name, [x, u], [xdot], ["x", "u"], ["xdot"])


def casadi_f_loaded(p: Params, *, name: str = "f_loaded") -> ca.Function:
    """CasADi Function ``f(x[8], u[2], f_load[2]) -> xdot[8]``: :func:`casadi_f` with a force on the load."""
    x = ca.SX.sym("x", 8)
    u = ca.SX.sym("u", 2)
    fl = ca.SX.sym("f_load", 2)
    xdot = _f(x, u, p, _CASADI, ca.DM(damping_matrix(p)), fl)
    return ca.Function(name, [x, u, fl], [xdot], ["x", "u", "f_load"], ["xdot"])


def jacobians(p: Params, x: np.ndarray | None = None, u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Continuous Jacobians (A_c (8, 8), B_c (8, 2)) of the analytic model by CasADi AD.

    Defaults to the hover equilibrium x = 0, u = u_e.
    """
    xs = ca.SX.sym("x", 8)
    us = ca.SX.sym("u", 2)
    xdot = casadi_f(p)(xs, us)
    J = ca.Function("J", [xs, us], [ca.jacobian(xdot, xs), ca.jacobian(xdot, us)])
    x0 = np.zeros(8) if x is None else np.asarray(x, float)
    u0 = np.array(p.u_hover) if u is None else np.asarray(u, float)
    A, B = J(x0, u0)
    return np.array(A), np.array(B)


def energy(x: np.ndarray, p: Params) -> float:
    """Mechanical energy (kinetic + potential, J) of state x (8,): a check on the equations."""
    q, qd = np.asarray(x[:4], float), np.asarray(x[4:], float)
    M, _, _, _ = terms(q, qd, p)
    _, y, th, ph = q
    V = p.g * (p.m3 * y + p.m2 * (y - p.a2 * np.cos(th)) + p.m1 * (y - p.a3 * np.cos(th) - p.l * np.cos(ph)))
    return float(0.5 * qd @ M @ qd + V)


def discrete_model(p: Params, Ts: float, substeps: int, G: np.ndarray | None = None) -> ca.Function:
    """``F(x[8], v[2]) -> x_next[8]``: ``substeps`` explicit RK4 steps over Ts of the analytic model, u = G v.

    The input is held over the interval (zero-order hold, as the plant applies it). ``G`` defaults to
    the identity (v = u = [T, M]); the mixer matrix makes v the motor thrusts [T_l, T_r].
    """
    fc = casadi_f(p)
    x = ca.SX.sym("x", 8)
    v = ca.SX.sym("v", 2)
    u = v if G is None else ca.mtimes(ca.DM(G), v)
    xk = rk4(lambda xk: fc(xk, u), x, Ts / substeps, substeps)
    return ca.Function("F", [x, v], [xk], ["x", "v"], ["x_next"])


def rk4(f: Callable[[Any], Any], x: Any, h: Any, steps: int) -> Any:
    """``steps`` explicit RK4 steps of length h of xdot = f(x), from x (numbers or CasADi expressions)."""
    xk = x
    for _ in range(steps):
        k1 = f(xk)
        k2 = f(xk + h / 2 * k1)
        k3 = f(xk + h / 2 * k2)
        k4 = f(xk + h * k3)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xk


def rk4_variational(Jf: Callable[[Any, Any], Any], x: Any, S: Any, h: Any,
                    stages: Sequence[tuple[Any, Any]]) -> tuple[Any, Any]:
    """One RK4 step of length h of xdot = f(x, u) and of its sensitivity S = dx / dz (CasADi expressions).

    The scheme's variational equations: each stage's sensitivity is the model's Jacobian times the
    sensitivity of its argument. ``Jf(x, u) -> (xdot, d xdot / d[x, u])``; ``stages`` the input u and its
    sensitivity E = du / dz at the start, the middle and the end of the step.
    """
    (u1, E1), (uh, Eh), (u4, E4) = stages
    k1, J1 = Jf(x, u1)
    K1 = ca.mtimes(J1, ca.vertcat(S, E1))
    k2, J2 = Jf(x + h / 2 * k1, uh)
    K2 = ca.mtimes(J2, ca.vertcat(S + h / 2 * K1, Eh))
    k3, J3 = Jf(x + h / 2 * k2, uh)
    K3 = ca.mtimes(J3, ca.vertcat(S + h / 2 * K2, Eh))
    k4, J4 = Jf(x + h * k3, u4)
    K4 = ca.mtimes(J4, ca.vertcat(S + h * K3, E4))
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), S + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
