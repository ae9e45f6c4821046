"""The analytic model (:mod:`uavrig.model.equations`) with some joints locked, simulated with sensitivities.

A locked joint has zero velocity and acceleration; the constraint force takes up its row of the
equations, so the free coordinates obey M_ff qdd_f = (L u - D qd - h - Q)_f with M, h, Q, L and D the
model's own terms at the full configuration (locked coordinates at their held values). The fitted
parameters enter as CasADi symbols, so one call returns the simulated outputs and their exact
derivatives with respect to the parameters and the initial state (forward sensitivities through a
fixed-step RK4, unrolled over the samples with ``mapaccum``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from uavrig.coords import OUTPUT_NAMES
from uavrig.model import equations as model
from uavrig.params import Params

#: Parameters the analytic model depends on (Params fields that are numbers; not the limits).
MODEL_PARAMS: tuple[str, ...] = ("m1", "m2", "m3", "m4", "a1", "a2", "a3", "l", "I_S1", "I_S2",
                                 "c_x", "c_y", "c_theta", "c_phi", "g")
#: Largest RK4 step of the fitting model [s]; each sample interval is cut into equal steps below it.
DEFAULT_MAX_STEP = 0.005


@dataclass(frozen=True)
class LockedModel:
    """The analytic model with joints locked: free coordinates, their state layout and outputs.

    Attributes:
        base: Parameter values of everything not fitted.
        fit: Names of the parameters given as symbols (in this order in ``p``).
        locked: Locked coordinate -> held value.
        free: Free coordinate indices into q = [x, y, theta, phi].

    """

    base: Params
    fit: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]

    @property
    def free(self) -> tuple[int, ...]:
        """Indices of the free coordinates in q."""
        names = dict(self.locked)
        return tuple(i for i, n in enumerate(OUTPUT_NAMES) if n not in names)

    @property
    def free_names(self) -> tuple[str, ...]:
        """Names of the free coordinates."""
        return tuple(OUTPUT_NAMES[i] for i in self.free)

    @property
    def nx(self) -> int:
        """Size of the reduced state [q_f; qd_f]."""
        return 2 * len(self.free)

    def rhs(self) -> ca.Function:
        """CasADi Function ``xdot(xf, u, p)`` of the reduced state."""
        return _rhs(self)

    def full_q(self, xf: Any) -> tuple[Any, Any]:
        """(q (4,), qd (4,)) as CasADi expressions from the reduced state ``xf``."""
        held = dict(self.locked)
        nf = len(self.free)
        q, qd, k = [], [], 0
        for n in OUTPUT_NAMES:
            if n in held:
                q.append(held[n])
                qd.append(0.0)
            else:
                q.append(xf[k])
                qd.append(xf[nf + k])
                k += 1
        return ca.vertcat(*q), ca.vertcat(*qd)


@lru_cache(maxsize=64)
def _rhs(lm: LockedModel) -> ca.Function:
    xf = ca.SX.sym("xf", lm.nx)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", len(lm.fit))
    sp = model.ParamsView(lm.base, {n: p[i] for i, n in enumerate(lm.fit)})
    q, qd = lm.full_q(xf)
    M, h, Q, L = model.casadi_terms(q, qd, sp)  # the model's own terms, written once there
    rhs = ca.mtimes(L, u) - ca.mtimes(model.casadi_damping(sp), qd) - h - Q
    f = list(lm.free)
    qdd = ca.solve(M[f, f], rhs[f])
    nf = len(f)
    return ca.Function("locked_rhs", [xf, u, p], [ca.vertcat(xf[nf:], qdd)])


@lru_cache(maxsize=64)
def _step(lm: LockedModel, nsub: int) -> ca.Function:
    """One sample interval: nsub RK4 steps of dt / nsub with the input held."""
    f = _rhs(lm)
    x = ca.SX.sym("x", lm.nx)
    u = ca.SX.sym("u", 2)
    dt = ca.SX.sym("dt")
    p = ca.SX.sym("p", len(lm.fit))
    xk = model.rk4(lambda xk: f(xk, u, p), x, dt / nsub, nsub)
    return ca.Function("step", [x, u, dt, p], [xk])


class Simulator:
    """Simulated outputs of one dataset and their Jacobian with respect to (x0, p).

    Args:
        lm: The locked model.
        t: Sample times (K,) [s].
        u: Input [T, M] held over each interval (K, 2) [N, N m].
        outputs: Names of the free outputs to return (a subset of the free coordinates).
        max_step: Largest RK4 step [s].

    """

    def __init__(self, lm: LockedModel, t: np.ndarray, u: np.ndarray, outputs: Sequence[str],
                 max_step: float = DEFAULT_MAX_STEP) -> None:
        self.lm = lm
        dts = np.diff(np.asarray(t, float))
        nsub = max(1, int(np.ceil(dts.max() / max_step - 1e-9)))
        n = len(dts)
        step = _step(lm, nsub).mapaccum(n)
        x0 = ca.MX.sym("x0", lm.nx)
        p = ca.MX.sym("p", len(lm.fit))
        X = step(x0, ca.DM(np.asarray(u, float)[:-1].T), ca.DM(dts).T, ca.repmat(p, 1, n))
        X = ca.horzcat(x0, X)
        idx = [lm.free_names.index(o) for o in outputs]
        Y = X[idx, :].T  # (K, ny)
        Yv = ca.vec(Y)
        z = ca.vertcat(x0, p)
        self._sim = ca.Function("sim", [x0, p], [Y])
        self._jac = ca.Function("simjac", [x0, p], [Y, ca.jacobian(Yv, z)])
        self.ny = len(idx)
        self.k = len(t)

    def outputs(self, x0: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Simulated outputs (K, ny)."""
        return np.array(self._sim(x0, p))

    def outputs_and_jacobian(self, x0: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Simulated outputs (K, ny) and d vec(Y) / d [x0; p] (K ny, nx + np), outputs stacked column-wise."""
        Y, J = self._jac(x0, p)
        return np.array(Y), np.array(J)


def simulate(params: Params, locked: Mapping[str, float], x0_free: np.ndarray, t: np.ndarray,
             u: np.ndarray, outputs: Sequence[str] | None = None, max_step: float = DEFAULT_MAX_STEP) -> np.ndarray:
    """Outputs (K, ny) of the locked analytic model for parameters ``params`` (nothing symbolic)."""
    lm = LockedModel(params, (), tuple(sorted(locked.items())))
    outs = list(outputs) if outputs is not None else list(lm.free_names)
    return Simulator(lm, t, u, outs, max_step).outputs(np.asarray(x0_free, float), np.zeros(0))
