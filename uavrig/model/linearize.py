"""Linearization about hover, from the MuJoCo model (default) or from the analytic model, and its
zero-order-hold discretization.

MuJoCo route: ``mujoco.mjd_transitionFD`` on a copy of the plant compiled with the Euler integrator
and implicit damping disabled. For that integrator one step is qvel' = qvel + h qacc(qpos, qvel, ctrl),
so the velocity rows of the transition Jacobian, minus the identity and divided by h, are exactly the
continuous Jacobians d qacc / d(qpos, qvel, ctrl); the position rows of A_c are [0 I]. The result is
mapped to the thesis's state (absolute phi) and to the input u = [T, M] through the mixer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from uavrig import coords
from uavrig.model import equations as model
from uavrig.model.plant import build_model
from uavrig.params import Params
from uavrig.timegrid import TS_DEFAULT

Source = Literal["mujoco", "analytic"]
SOURCES: tuple[str, ...] = ("mujoco", "analytic")

_FD_TIMESTEP = 1e-3  # any step works: the 1/h scaling removes it exactly
_FD_EPS = 1e-6


def mujoco_jacobians(
    p: Params, x: np.ndarray | None = None, u: np.ndarray | None = None, *, eps: float = _FD_EPS
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous Jacobians (A_c (8, 8), B_c (8, 2)) of the MuJoCo model, thesis coordinates, u = [T, M].

    Args:
        p: Rig parameters.
        x: Operating state (8,); hover (zeros) by default.
        u: Operating input [T, M] (2,); hover u_e by default.
        eps: Finite-difference perturbation (centred differences).

    """
    m = build_model(p, scene=False, timestep=_FD_TIMESTEP, integrator="Euler", eulerdamp=False)
    # Travel limits must not act at the operating point; they are far from it, but make sure.
    d = mujoco.MjData(m)
    x0 = np.zeros(coords.NX) if x is None else np.asarray(x, float)
    u0 = np.array(p.u_hover) if u is None else np.asarray(u, float)
    qpos, qvel = coords.mujoco_from_state(x0)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    d.ctrl[:] = coords.motors_from_input(u0, p.a1)
    mujoco.mj_forward(m, d)
    if d.nefc:
        raise ValueError("cannot linearize where a travel limit is active")
    nv = m.nv
    A = np.zeros((2 * nv + m.na, 2 * nv + m.na))
    B = np.zeros((2 * nv + m.na, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, A, B, None, None)
    h = m.opt.timestep
    A_mj = np.zeros((2 * nv, 2 * nv))
    A_mj[:nv, nv:] = np.eye(nv)
    A_mj[nv:, :] = (A[nv:, :] - np.hstack([np.zeros((nv, nv)), np.eye(nv)])) / h
    B_motor = np.zeros((2 * nv, m.nu))
    B_motor[nv:, :] = B[nv:, :] / h
    S = coords.MJ_TO_STATE
    A_c = S @ A_mj @ coords.STATE_TO_MJ
    B_c = S @ B_motor @ np.linalg.inv(coords.mixer_matrix(p.a1))
    return A_c, B_c


def analytic_jacobians(
    p: Params, x: np.ndarray | None = None, u: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous Jacobians (A_c (8, 8), B_c (8, 2)) of the analytic model (CasADi AD)."""
    return model.jacobians(p, x, u)


@dataclass(frozen=True)
class LinearModel:
    """Linearization about hover and its ZOH discretization.

    Attributes:
        A_c, B_c, C_c, D_c: Continuous model (8x8, 8x2, 4x8, 4x2), thesis state order.
        A_d, B_d, C_d, D_d: Discrete model at Ts (zero-order hold).
        Ts: Sample period [s].
        x_e, u_e: Operating point (8,), (2,); the model is in deviations from it.
        source: "mujoco" or "analytic".

    """

    A_c: np.ndarray
    B_c: np.ndarray
    C_c: np.ndarray
    D_c: np.ndarray
    A_d: np.ndarray
    B_d: np.ndarray
    C_d: np.ndarray
    D_d: np.ndarray
    Ts: float
    x_e: np.ndarray = field(default_factory=lambda: np.zeros(coords.NX))
    u_e: np.ndarray = field(default_factory=lambda: np.zeros(coords.NU))
    source: str = "mujoco"



def output_matrices() -> tuple[np.ndarray, np.ndarray]:
    """C_c = [I4 0] (4, 8) and D_c = 0 (4, 2): the four positions are measured."""
    return np.hstack([np.eye(4), np.zeros((4, 4))]), np.zeros((4, 2))


def discretize(A_c: np.ndarray, B_c: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization (A_d, B_d) at sample period Ts [s] (python-control c2d)."""
    C, D = output_matrices()
    import control  # here: importing python-control takes seconds

    sysd = control.c2d(control.ss(A_c, B_c, C, D), Ts, method="zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B)


def linearize(p: Params | None = None, *, Ts: float = TS_DEFAULT, source: Source = "mujoco") -> LinearModel:
    """Linearize the rig about hover (x_e = 0, u_e = [(m1 + m2 + m3) g, 0]) and discretize at Ts.

    Args:
        p: Rig parameters (Table 1 by default).
        Ts: Sample period [s] of the discrete model.
        source: "mujoco" (finite differences of the MJCF plant, the default for controller design) or
            "analytic" (CasADi Jacobians of the Lagrangian model).

    """
    p = p or Params()
    if source not in SOURCES:
        raise ValueError(f"unknown linearization source '{source}'; expected one of {list(SOURCES)}")
    if not Ts > 0:
        raise ValueError(f"sample period Ts must be positive, got {Ts}")
    jac = mujoco_jacobians if source == "mujoco" else analytic_jacobians
    A_c, B_c = jac(p)
    C, D = output_matrices()
    A_d, B_d = discretize(A_c, B_c, Ts)
    return LinearModel(
        A_c=A_c, B_c=B_c, C_c=C, D_c=D, A_d=A_d, B_d=B_d, C_d=C.copy(), D_d=D.copy(), Ts=Ts,
        x_e=np.zeros(coords.NX), u_e=np.array(p.u_hover), source=source,
    )
