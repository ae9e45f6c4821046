"""Extended Kalman filter on the analytic model: the NMPC's default state estimator.

Model: x_{k+1} = F(x_k, u_k) + w_k, y_k = C x_k + v_k, with F the same RK4 discretization the OCP
uses (:func:`uavrig.nmpc.ocp.discrete_model`), A_k = dF/dx by CasADi AD at (x_k|k, u_k),
C = [I 0] (positions and angles measured), w ~ N(0, Q_e), v ~ N(0, R_e).

Per sample (filter form, the estimate used for control includes the newest measurement):
``update(y_k)`` corrects the prediction x_k|k-1 with y_k (Joseph form, so P stays symmetric positive
definite) and returns x_k|k; after the input u_k is chosen, ``predict(u_k)`` forms x_k+1|k and P_k+1|k.
The first ``update`` initialises the filter from y_0 with zero velocities (the runs start at rest),
P_0 = diag(R_e diagonal, p0_velocity^2 for the rates).

Default tuning (documented in docs/nmpc.md):
- R_e = diag(1e-6, 1e-6, 1e-6, 1e-6): 1 mm and 1 mrad standard deviations, above the sensors'
  quantization (x about 6 um, 12-bit angles 1.5 mrad / sqrt(12) = 0.44 mrad) to leave room for noise.
- Q_e: unmodelled accelerations (friction, thrust-curve error, the rope) of standard deviation
  sigma_a = 0.5 m/s^2 on x and y and 2 rad/s^2 on theta and phi, entering over one sample:
  velocity variance (sigma_a Ts)^2, position variance (sigma_a Ts^2 / 2)^2 (off-diagonal terms dropped).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from uavrig.coords import NX, NY
from uavrig.nmpc.ocp import discrete_model
from uavrig.params import Params


def default_process_noise(Ts: float, sigma_lin: float = 0.5, sigma_ang: float = 2.0) -> np.ndarray:
    """Diagonal of Q_e (8,) from acceleration standard deviations [m/s^2, rad/s^2] over one sample Ts."""
    s = np.array([sigma_lin, sigma_lin, sigma_ang, sigma_ang])
    return np.concatenate([(s * Ts**2 / 2) ** 2, (s * Ts) ** 2])


DEFAULT_R: tuple[float, ...] = (1e-6, 1e-6, 1e-6, 1e-6)


@dataclass(frozen=True, kw_only=True)
class EKFSettings:
    """EKF tuning.

    Attributes:
        Ts: Sample period [s].
        substeps: RK4 steps per sample (as the OCP).
        Q: Diagonal of the process noise covariance (8,); None gives :func:`default_process_noise`.
        R: Diagonal of the measurement noise covariance (4,).
        p0_velocity: Initial standard deviation of the velocity estimates [m/s, rad/s].

    """

    Ts: float = 0.05
    substeps: int = 2
    Q: tuple[float, ...] | None = None
    R: tuple[float, ...] = DEFAULT_R
    p0_velocity: float = 0.5

    def __post_init__(self) -> None:
        for name, n in (("Q", NX), ("R", NY)):
            val = getattr(self, name)
            if val is None:
                continue
            arr = np.asarray(val, dtype=float).ravel()
            if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ValueError(f"EKF setting '{name}' must be {n} finite non-negative numbers, got {val!r}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        if np.any(np.asarray(self.R) <= 0):
            raise ValueError(f"EKF setting 'R' must be positive, got {self.R!r}")


class EKF:
    """Extended Kalman filter for the rig (state (8,), outputs y = [x, y, theta, phi] (4,)).

    Args:
        params: Rig parameters.
        settings: Tuning.

    """

    def __init__(self, params: Params, settings: EKFSettings | None = None) -> None:
        self.settings = settings or EKFSettings()
        s = self.settings
        F = discrete_model(params, s.Ts, s.substeps)
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", 2)
        xn = F(x, u)
        self._FA = ca.Function("ekf_FA", [x, u], [xn, ca.jacobian(xn, x)])
        self.Q = np.diag(default_process_noise(s.Ts) if s.Q is None else np.array(s.Q))
        self.R = np.diag(np.array(s.R))
        self.x: np.ndarray | None = None
        self.P = np.zeros((NX, NX))
        self._eye = np.eye(NX)

    def reset(self, x0: Sequence[float] | None = None) -> None:
        """Forget the estimate; the next :meth:`update` initialises from its measurement (or from x0)."""
        if x0 is None:
            self.x = None
        else:
            self.x = np.array(x0, dtype=float)
            self.P = self._initial_covariance()

    def _initial_covariance(self) -> np.ndarray:
        return np.diag(np.concatenate([np.diag(self.R), np.full(NX - NY, self.settings.p0_velocity**2)]))

    def update(self, y: np.ndarray) -> np.ndarray:
        """Correct with the measurement y (4,); returns the filtered estimate x_k|k (8,)."""
        y = np.asarray(y, dtype=float)
        if self.x is None:
            self.x = np.concatenate([y, np.zeros(NX - NY)])
            self.P = self._initial_covariance()
            return self.x.copy()
        # C = [I 0] (NY x NX) picks the first NY entries, so C P = P[:NY], C P C' = P[:NY, :NY],
        # C x = x[:NY] and K C = [K 0]: the same numbers without the products by C.
        P = self.P
        K = np.linalg.solve(P[:NY, :NY] + self.R, P[:NY]).T
        self.x = self.x + K @ (y - self.x[:NY])
        IKC = self._eye.copy()
        IKC[:, :NY] -= K
        self.P = IKC @ P @ IKC.T + K @ self.R @ K.T
        return self.x.copy()

    def predict(self, u: np.ndarray) -> np.ndarray:
        """Propagate with the input u (2,) applied over the coming sample; returns x_k+1|k (8,)."""
        if self.x is None:
            raise RuntimeError("EKF.predict called before the first update")
        xn, A = self._FA(self.x, np.asarray(u, dtype=float))
        A = np.asarray(A)
        self.x = np.asarray(xn).ravel()
        self.P = A @ self.P @ A.T + self.Q
        return self.x.copy()
