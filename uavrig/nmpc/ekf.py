"""Extended Kalman filter on the analytic model: the NMPC's default state estimator.

x_{k+1} = F(x_k, u_k) + w_k, y_k = C x_k + v_k with F the OCP's RK4 discretization, C = [I 0]:
``update(y_k)`` (Joseph form) gives x_k|k, ``predict(u_k)`` then x_k+1|k. Both steps are compiled
CasADi functions (cached like the OCP's). Tuning and its reasons are in docs/nmpc.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from uavrig import validate
from uavrig.coords import NX, NY
from uavrig.nmpc import cache
from uavrig.nmpc.augment import Augmentation
from uavrig.nmpc.ocp import MAX_SUBSTEPS, SymbolicParams, model_jacobian, param_vector, stage_function
from uavrig.params import Params
from uavrig.timegrid import TS_DEFAULT


def default_process_noise(Ts: float, sigma_lin: float = 0.5, sigma_ang: float = 2.0) -> np.ndarray:
    """Diagonal of Q_e (8,) from acceleration standard deviations [m/s^2, rad/s^2] over one sample Ts."""
    s = np.array([sigma_lin, sigma_lin, sigma_ang, sigma_ang])
    return np.concatenate([(s * Ts**2 / 2) ** 2, (s * Ts) ** 2])


DEFAULT_R: tuple[float, ...] = (1e-6, 1e-6, 1e-6, 1e-6)
#: Offset-free: the input disturbances' random walk, variance per sample of [d_T, d_M] [N^2, (N m)^2].
DEFAULT_Q_DISTURBANCE: tuple[float, ...] = (2.5e-3, 2.5e-5)
#: Offset-free: their initial standard deviations [N, N m].
DEFAULT_P0_DISTURBANCE: tuple[float, ...] = (1.0, 0.1)
#: With a motor lag: the lagged input's process noise, variance per sample [N^2, (N m)^2].
DEFAULT_Q_LAG: float = 1e-4


@dataclass(frozen=True, kw_only=True)
class EKFSettings:
    """EKF tuning; each field's limits are declared with it (:mod:`uavrig.validate`).

    Attributes:
        Ts: Sample period [s].
        substeps: RK4 steps per sample (as the OCP).
        Q: Diagonal of the process noise covariance (8,); None gives :func:`default_process_noise`.
        R: Diagonal of the measurement noise covariance (4,).
        p0_velocity: Initial standard deviation of the velocity estimates [m/s, rad/s].
        Q_disturbance: Offset-free: variance per sample of the input disturbances' random walk (2,).
        p0_disturbance: Offset-free: initial standard deviation of the disturbances (2,) [N, N m].
        Q_lag: With a motor lag: variance per sample of the lagged input's process noise.

    """

    Ts: float = validate.setting(TS_DEFAULT, validate.Number(lo=0, lo_open=True, what="s"))
    substeps: int = validate.setting(2, validate.Integer(lo=1, hi=MAX_SUBSTEPS))
    Q: tuple[float, ...] | None = validate.setting(
        None, validate.Nullable(validate.ListOf(validate.Number(lo=0), length=NX, what="finite numbers >= 0"))
    )
    R: tuple[float, ...] = validate.setting(
        DEFAULT_R, validate.ListOf(validate.Number(lo=0, lo_open=True), length=NY, what="finite numbers > 0")
    )
    p0_velocity: float = validate.setting(0.5, validate.Number(lo=0, lo_open=True, what="m/s, rad/s"))
    Q_disturbance: tuple[float, ...] = validate.setting(
        DEFAULT_Q_DISTURBANCE, validate.ListOf(validate.Number(lo=0, lo_open=True), length=2,
                                                 what="finite numbers > 0 [N^2, (N m)^2]")
    )
    p0_disturbance: tuple[float, ...] = validate.setting(
        DEFAULT_P0_DISTURBANCE, validate.ListOf(validate.Number(lo=0, lo_open=True), length=2,
                                                  what="finite numbers > 0 [N, N m]")
    )
    Q_lag: float = validate.setting(DEFAULT_Q_LAG, validate.Number(lo=0, what="N^2 per sample"))

    def __post_init__(self) -> None:
        validate.check_fields(self)


class EKF:
    """Extended Kalman filter for the rig (state (8,), outputs y = [x, y, theta, phi] (4,)).

    Args:
        params: Rig parameters.
        settings: Tuning.
        compile: Compile the filter's two steps to C (cached); False runs them in CasADi's VM.
        parametric: The rig parameters as a runtime input of the prediction (one compiled library
            for every parameter set), as :class:`uavrig.nmpc.ocp.OCP`'s ``parametric``.

    The estimate and its covariance are kept as CasADi matrices between the steps (no conversion
    per sample); :attr:`x` and :attr:`P` give them as numpy arrays.
    """

    def __init__(
        self, params: Params, settings: EKFSettings | None = None, *, compile: bool = True, parametric: bool = False,
        aug: Augmentation | None = None,
    ) -> None:
        self.settings = settings or EKFSettings()
        self.parametric = parametric
        #: The model's additions (:mod:`uavrig.nmpc.augment`), or None: the 8-state filter.
        self.aug = aug if aug is not None and aug.active else None
        #: The filter's state dimension: 8, or the augmented state's (x, lagged input, disturbances,
        #: commands in flight).
        self.nx = NX if self.aug is None else self.aug.nx_ekf
        self.param_args: tuple[ca.DM, ...] = (ca.DM(param_vector(params)),) if parametric else ()
        s = self.settings
        q = default_process_noise(s.Ts) if s.Q is None else np.array(s.Q)
        self._u_hover = np.array(params.u_hover, dtype=float)
        if self.aug is not None:
            a = self.aug
            q = np.concatenate([q, np.full(a.na, s.Q_lag), np.array(s.Q_disturbance)[: a.nd], np.zeros(2 * a.nbuf)])
        self.Q = np.diag(q)
        self.R = np.diag(np.array(s.R))
        fns = self._functions(params)
        #: ``update`` and ``predict`` as CasADi graphs (uncompiled), for composing them with others.
        self.graphs: list[ca.Function] = list(fns)
        self.compiled = False
        if compile:
            label = f"EKF RK4x{s.substeps}" + (", parametric" if parametric else "")
            fns, self.compiled = cache.compiled_many(fns, label=label)
        self._update_fn, self._predict_fn = fns[:2]
        #: With the additions: ``x0(x_e[, p]) -> x_o``, the OCP's first state from the estimate
        #: (:meth:`uavrig.nmpc.augment.Augmentation.initial_state`); None without.
        self._x0_fn = fns[2] if self.aug is not None else None
        #: The estimate (nx x 1) and its covariance (nx x nx) in the compiled functions' own form: the fused RTI
        #: step (``uavrig.nmpc.rti``) reads and writes them in place of ``x`` / ``P`` (no numpy round trip).
        self.x_dm: ca.DM | None = None
        self.P_dm = ca.DM(self.nx, self.nx)

    def _functions(self, params: Params) -> list[ca.Function]:
        """``update(x, P, y) -> (x, P)`` and ``predict(x, P, u) -> (x, P)`` as CasADi functions.

        With ``parametric``, ``predict(x, P, u, p)`` takes the parameter vector as a last input.
        """
        nx = self.nx
        x, y, u = ca.SX.sym("x", nx), ca.SX.sym("y", NY), ca.SX.sym("u", 2)
        P = ca.SX.sym("P", nx, nx)
        R = ca.DM(self.R)
        # C = [I 0] picks the first NY entries, so C P = P[:NY, :], C P C' = P[:NY, :NY] and
        # K C = [K 0]: the same numbers without the products by C.
        K = ca.solve(P[:NY, :NY] + R, P[:NY, :]).T
        IKC = ca.SX.eye(nx)
        IKC[:, :NY] -= K
        update = ca.Function(
            "uavrig_ekf_update",
            [x, P, y],
            [x + ca.mtimes(K, y - x[:NY]), ca.mtimes([IKC, P, IKC.T]) + ca.mtimes([K, R, K.T])],
            ["x", "P", "y"],
            ["x_u", "P_u"],
        )
        s = self.settings
        sym = SymbolicParams(params) if self.parametric else None
        pin = [] if sym is None else [sym.sym]
        if self.aug is not None:
            Jf = model_jacobian(params if sym is None else sym)
            return [update, self.aug.ekf_predict(Jf, pin, s.substeps, self.Q),
                    self.aug.initial_state(Jf, pin, s.substeps)]
        xn, J = stage_function(params if sym is None else sym, s.Ts, s.substeps)(x, u, *pin)
        A = J[:, :NX]
        P_p = ca.mtimes([A, P, A.T]) + ca.DM(self.Q)
        predict = ca.Function(
            "uavrig_ekf_predict", [x, P, u, *pin], [xn, P_p], ["x", "P", "u", *["p"] * len(pin)], ["x_p", "P_p"]
        )
        return [update, predict]

    @property
    def x(self) -> np.ndarray | None:
        """The current estimate (8,) (after :meth:`update`: x_k|k; after :meth:`predict`: x_k+1|k), or None."""
        return None if self.x_dm is None else self.x_dm.full().ravel()

    @x.setter
    def x(self, value: Sequence[float] | None) -> None:
        self.x_dm = None if value is None else ca.DM(np.asarray(value, dtype=float).ravel())

    @property
    def P(self) -> np.ndarray:
        """Covariance (8, 8) of the current estimate."""
        return self.P_dm.full()

    @P.setter
    def P(self, value: np.ndarray) -> None:
        self.P_dm = ca.DM(np.asarray(value, dtype=float))

    def reset(self, x0: Sequence[float] | None = None) -> None:
        """Forget the estimate; the next :meth:`update` initialises from its measurement (or from x0)."""
        if x0 is None:
            self.x_dm = None
        else:
            self.x = x0
            self.P = self.initial_covariance()

    def initial_covariance(self) -> np.ndarray:
        """The covariance (nx, nx) an estimate starts from: R on the measured positions, p0_velocity^2 on the
        rates; with the additions 0.5^2 on the lagged input, p0_disturbance^2 on the disturbances and zero on
        the commands in flight (known exactly).
        """
        p0 = np.concatenate([np.diag(self.R), np.full(NX - NY, self.settings.p0_velocity**2)])
        if self.aug is not None:
            a = self.aug
            p0 = np.concatenate([p0, np.full(a.na, 0.5**2), np.array(self.settings.p0_disturbance)[: a.nd] ** 2,
                                 np.zeros(2 * a.nbuf)])
        return np.diag(p0)

    def initial_state(self, y: np.ndarray) -> np.ndarray:
        """The estimate a run starts from: positions y (4,), zero rates; the lagged input and the commands in
        flight at hover, no disturbance (the runs start at rest, the motors at hover).
        """
        x = np.concatenate([np.asarray(y, dtype=float).ravel(), np.zeros(NX - NY)])
        if self.aug is None:
            return x
        a = self.aug
        return np.concatenate([x, np.tile(self._u_hover, a.na // 2), np.zeros(a.nd), np.tile(self._u_hover, a.nbuf)])

    def update_dm(self, y: np.ndarray) -> ca.DM:
        """:meth:`update` returning the estimate as a CasADi matrix (8, 1) (what the OCP takes)."""
        if self.x_dm is None:  # the runs start at rest: positions from y, zero rates
            self.x = self.initial_state(y)
            self.P = self.initial_covariance()
        else:
            self.x_dm, self.P_dm = self._update_fn(self.x_dm, self.P_dm, y)
        return self.x_dm

    def update(self, y: np.ndarray) -> np.ndarray:
        """Correct with the measurement y (4,); returns the filtered estimate x_k|k (8,)."""
        return self.update_dm(y).full().ravel()

    def predict(self, u: np.ndarray) -> np.ndarray:
        """Propagate with the input u (2,) applied over the coming sample; returns x_k+1|k (8,)."""
        self.predict_dm(u)
        assert self.x_dm is not None
        return self.x_dm.full().ravel()

    def ocp_state_dm(self) -> ca.DM:
        """The OCP's first state from the current estimate: the estimate itself, or with the additions
        the state predicted through the commands in flight (with the lagged input and the last command).
        """
        if self.x_dm is None:
            raise RuntimeError("EKF.ocp_state_dm called before the first update")
        if self._x0_fn is None:
            return self.x_dm
        return self._x0_fn(self.x_dm, *self.param_args)

    def disturbance(self) -> np.ndarray:
        """The input disturbance estimate [d_T, d_M] (2,) (zeros unless offset-free)."""
        a = self.aug
        if a is None or not a.nd or self.x_dm is None:
            return np.zeros(2)
        x = np.asarray(self.x_dm.nonzeros())
        return x[NX + a.na : NX + a.na + a.nd].copy()

    def predict_dm(self, u: np.ndarray) -> None:
        """:meth:`predict` without converting the result (the controller's path)."""
        if self.x_dm is None:
            raise RuntimeError("EKF.predict called before the first update")
        self.x_dm, self.P_dm = self._predict_fn(self.x_dm, self.P_dm, u, *self.param_args)
