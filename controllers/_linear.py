"""The common base of the linear controllers: their settings and the class that runs a design.

A linear controller (:mod:`uavrig.controllers.pole_placement`, :mod:`uavrig.controllers.lqr`) declares its
settings as a :class:`LinearSettings` subclass and computes its gains in ``_design`` with the pure
functions of :mod:`uavrig.controllers._linear_design`; :class:`LinearController` runs them with the
:class:`~uavrig.controllers._linear_law.LinearLaw` and provides ``poles()`` and ``export()``. How the pieces
fit (deviations from hover, the augmented model, the observer forms, anti-windup) is described in
``docs/controllers.md``.

The names of the two other modules are re-exported here, so ``from uavrig.controllers._linear import
place_poles`` keeps working.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from uavrig.controllers._linear_design import (  # noqa: F401 - re-exported
    POLE_TOL,
    REPEAT_SPLIT,
    kalman_gain,
    lqr_gain,
    match_poles,
    observer_gain_place,
    place_poles,
    split_repeated,
)
from uavrig.controllers._linear_latency import LatencyDesign, LatencyLaw, LatencySpec
from uavrig.controllers._linear_law import (  # noqa: F401 - re-exported
    ANTI_WINDUP_MODES,
    EXPORTED_LATENCY_LAW,
    EXPORTED_LAW,
    N_AUG,
    N_INT,
    OBSERVER_FORMS,
    OBSERVER_INITS,
    LinearDesign,
    LinearLaw,
    applied_input,
    augment,
    quasi_steady_feedforward,
)

from uavrig import coords, validate
from uavrig.controller import Controller, DesignModel, FeedbackLaw, Reference, Status, StepInfo, reference_derivatives
from uavrig.model.latency import LATENCY_KEYS, Latency, latency_model


class Poles(validate.Spec):
    """Discrete poles: a list of numbers, complex numbers, strings such as "0.9+0.15j", or [re, im] pairs.

    Checked: the length (``n``), each entry finite, all inside the unit circle, conjugate pairs
    complete. Returns a complex array (n,).
    """

    expect = "a list of poles (numbers, 'a+bj' strings or [re, im] pairs)"

    def __init__(self, n: int | None = None) -> None:
        self.n = n

    def check(self, value: Any, path: str = "") -> np.ndarray:
        """The poles as a complex array, or :class:`~uavrig.validate.BadValueError` naming ``path``."""
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            raise validate.BadValueError(path, f"expected {self.expect}, got {type(value).__name__} {value!r}")
        out = []
        for i, v in enumerate(value):
            try:
                if isinstance(v, bool):
                    raise TypeError
                if isinstance(v, str):
                    z = complex(v.replace(" ", "").replace("i", "j"))
                elif isinstance(v, Sequence) and len(v) == 2:
                    z = complex(float(v[0]), float(v[1]))
                else:
                    z = complex(v)
            except (TypeError, ValueError):
                raise validate.BadValueError(
                    f"{path}[{i}]", f"expected a pole (number, 'a+bj' or [re, im]), got {v!r}") from None
            if not np.isfinite(z):
                raise validate.BadValueError(f"{path}[{i}]", f"pole must be finite, got {v!r}")
            out.append(z)
        arr = np.array(out, dtype=complex)
        if self.n is not None and arr.size != self.n:
            raise validate.BadValueError(path, f"expected {self.n} poles, got {arr.size}")
        if np.any(np.abs(arr) >= 1.0):
            bad = [str(z) for z in arr if abs(z) >= 1.0]
            raise validate.BadValueError(
                path, f"discrete poles must lie inside the unit circle (|p| < 1), got {bad}")
        if match_poles(np.conj(arr), arr) > 1e-12:
            raise validate.BadValueError(path, "complex poles must come in conjugate pairs")
        return arr


class Weight(validate.Spec):
    """A weight or covariance matrix (n, n): a scalar (times I), n diagonal entries, or an n x n matrix.

    Checked: finite, symmetric, positive definite (``definite=True``) or semidefinite. Returns (n, n).
    """

    def __init__(self, n: int, *, definite: bool) -> None:
        self.n, self.definite = n, definite
        self.expect = f"a number, a list of {n} diagonal entries or a {n}x{n} matrix"

    def check(self, value: Any, path: str = "") -> np.ndarray:
        """The matrix (n, n), or :class:`~uavrig.validate.BadValueError` naming ``path``."""
        n = self.n
        bad = validate.BadValueError
        if isinstance(value, bool):
            raise bad(path, f"expected {self.expect}, got {value!r}")
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise bad(path, f"expected {self.expect}, got {value!r}") from None
        if a.ndim == 0:
            M = float(a) * np.eye(n)
        elif a.shape == (n,):
            M = np.diag(a)
        elif a.shape == (n, n):
            M = a
        else:
            raise bad(path, f"expected {self.expect}, got shape {a.shape}")
        if not np.all(np.isfinite(M)):
            raise bad(path, "entries must be finite")
        scale = max(1.0, np.abs(M).max())
        if not np.allclose(M, M.T, rtol=0, atol=1e-12 * scale):
            raise bad(path, "matrix must be symmetric")
        lo = float(np.linalg.eigvalsh(M).min())
        if self.definite and not lo > 0:
            raise bad(path, f"must be positive definite (smallest eigenvalue {lo:g})")
        if not self.definite and lo < -1e-12 * scale:
            raise bad(path, f"must be positive semidefinite (smallest eigenvalue {lo:g})")
        return M


def _as_setting_error(exc: validate.BadValueError) -> ValueError:
    return ValueError(f"setting '{exc.path}': {exc.message}")


def parse_complex_list(value: Any, key: str, n: int | None = None) -> np.ndarray:
    """Poles from settings (see :class:`Poles`) as a complex array (n,); ValueError naming ``key``."""
    try:
        return Poles(n).check(value, key)
    except validate.BadValueError as exc:
        raise _as_setting_error(exc) from None


def parse_weight(value: Any, key: str, n: int, *, definite: bool) -> np.ndarray:
    """A weight or covariance matrix (n, n) from settings (see :class:`Weight`); ValueError naming ``key``."""
    try:
        return Weight(n, definite=definite).check(value, key)
    except validate.BadValueError as exc:
        raise _as_setting_error(exc) from None


def check_keys(settings: Mapping[str, Any], known: Sequence[str], controller: str) -> None:
    """Refuse unknown setting keys, naming them and the known ones."""
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise validate.SettingsError([f"{controller}: unknown setting(s) {unknown}; known: {sorted(known)}"])


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearSettings:
    """The settings every linear design shares (its subclasses add their design's own)."""

    anti_windup: str = validate.setting("conditional", validate.Choice(ANTI_WINDUP_MODES))
    #: Use the reference's derivatives where it has them (minimum-jerk moves, waypoint ramps): a
    #: reference state and an input feed-forward (:func:`~uavrig.controllers._linear_law.quasi_steady_feedforward`).
    feedforward: bool = validate.setting(False, validate.Boolean())
    observer_init: str = validate.setting("measurement", validate.Choice(OBSERVER_INITS))
    observer_form: str = validate.setting("current", validate.Choice(OBSERVER_FORMS))
    #: The latency the design is made for (:mod:`uavrig.controllers._linear_latency`): None (off, the
    #: thesis's designs), "scenario" (the scenario's nominal values) or a :class:`Latency`.
    latency: Latency | str | None = validate.setting(None, LatencySpec())
    #: Add the hover input u_e to every command (default); false is the thesis's loop u = -K [x_hat; x_I].
    hover_feedforward: bool = validate.setting(True, validate.Boolean())
    #: Clip the command through the motors before the observer and the anti-windup see it (default); false
    #: for an unlimited actuator, whose applied input is the command (the thesis's simulations).
    motor_limit: bool = validate.setting(True, validate.Boolean())

    def __post_init__(self) -> None:
        validate.check_fields(self)


class LinearController(Controller):
    """Common part of the linear controllers: the loop law, logging, poles. Subclasses design the gains.

    Subclasses declare their settings as a :class:`LinearSettings` subclass in ``settings_class``
    (the accepted keys are its fields) and implement :meth:`_design` (checked settings ->
    :class:`LinearDesign`).
    """

    settings_class: ClassVar[type[LinearSettings]] = LinearSettings
    _estimator: str = "observer"

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        super().__init__(design, settings)  # checks the settings into self.config (a settings_class)
        observer_form = self.config.observer_form
        #: The latency the design is made for, or None (the thesis's 8-state design).
        self.latency: Latency | None = self._resolve_latency(design, self.config.latency)
        self.linear_design: LinearDesign | LatencyDesign
        self.law: LinearLaw | LatencyLaw
        if self.latency is None:
            self.linear_design = self._design(design, self.config)
            self.law = LinearLaw(self.linear_design, anti_windup=self.config.anti_windup,
                                 observer_init=self.config.observer_init, observer_form=observer_form,
                                 hover_feedforward=self.config.hover_feedforward,
                                 motor_limit=self.config.motor_limit)
        else:
            if not (self.config.hover_feedforward and self.config.motor_limit):
                raise ValueError(f"{self.name}: the thesis loop's settings (hover_feedforward: false, motor_limit: "
                                 "false) and 'latency' cannot be combined (the latency design keeps both)")
            if self.config.feedforward:
                raise ValueError(f"{self.name}: settings 'feedforward' and 'latency' cannot be combined "
                                 "(the reference feed-forward is made for the model without latency)")
            lin = design.linear
            model = latency_model(lin.A_c, lin.B_c, lin.C_d, design.Ts, self.latency)
            K, L = self._design_latency(design, self.config, model)
            self.linear_design = LatencyDesign(
                model=model, K=np.asarray(K, float), L=np.asarray(L, float), u_e=np.asarray(lin.u_e, float),
                x_e=np.asarray(lin.x_e, float), a1=float(design.params.a1),
                thrust_max=float(design.params.thrust_max))
            self.law = LatencyLaw(self.linear_design, anti_windup=self.config.anti_windup,
                                  observer_init=self.config.observer_init, observer_form=observer_form)
        self._reference: Reference | None = None
        self.estimator_label = f"{self._estimator}, {observer_form} form, from the measured outputs"
        if self.latency is not None:
            lat = self.latency
            self.estimator_label += (f" delayed by {1e3 * lat.measurement_delay:g} ms, through the commands in "
                                     f"flight (command delay {1e3 * lat.command_delay:g} ms, motor lag "
                                     f"{1e3 * lat.motor_tau:g} ms)")
        #: (F_x (8, 4), F_u (2, 4)) of the reference feed-forward, or None when it is off.
        self.feedforward_maps: tuple[np.ndarray, np.ndarray] | None = None
        if self.config.feedforward:
            self.feedforward_maps = quasi_steady_feedforward(design.linear.A_c, design.linear.B_c)

    def _design(self, design: DesignModel, config: Any) -> LinearDesign:
        raise NotImplementedError

    def _design_latency(self, design: DesignModel, config: Any, model: Any) -> tuple[np.ndarray, np.ndarray]:
        """K (2, n_z + 2) and L (n_xi, 4) on the latency model (:class:`~controllers._linear_latency.LatencyModel`)."""
        raise NotImplementedError(f"{self.name}: no design with latency")

    def _resolve_latency(self, design: DesignModel, setting: Latency | str | None) -> Latency | None:
        """The ``latency`` setting as a Latency (None when off); "scenario" takes the design model's."""
        if setting is None:
            return None
        if setting == "scenario":
            declared = design.latency
            if declared is None:
                raise ValueError(f"{self.name}: setting 'latency': 'scenario' needs a scenario's latency, and this "
                                 "design has none (give the values: motor_tau, command_delay, measurement_delay)")
            return Latency(**{k: float(declared.get(k, 0.0)) for k in LATENCY_KEYS})
        return setting

    @property
    def K(self) -> np.ndarray:
        """State-feedback gain (2, 10) on [x_hat; x_I]; with latency (2, n_z + 2) on [xi_hat; in flight; x_I]."""
        return self.linear_design.K

    @property
    def L(self) -> np.ndarray:
        """Predictor-form observer gain (8, 4); (n_xi, 4) with latency."""
        return self.linear_design.L

    def poles(self) -> dict[str, np.ndarray]:
        """Discrete eigenvalues: "closed loop" eig(A_aug - B_aug K) (10,), "observer" eig(A_d - L C_d) (8,)."""
        return self.linear_design.poles()

    def feedback_law(self) -> FeedbackLaw:
        """The design's loop law about hover (no saturation) for the margins (:mod:`uavrig.margins`)."""
        d, law = self.linear_design, self.law
        current = law.observer_form == "current"
        if isinstance(d, LatencyDesign):
            mdl = d.model
            Phi, G, C = mdl.Phi, mdl.G, mdl.C
        else:
            Phi, G, C = d.A_d, d.B_d, d.C_d
        M = law.current_gain if current else np.zeros_like(d.L)
        return FeedbackLaw(Phi=Phi, G=G, C=C, K=d.K, L=d.L, M=M, n_int=N_INT, Ts=float(self.design.Ts))

    def export(self) -> dict[str, Any]:
        """Everything a real-time loop needs to run this design without uavrig, as JSON-friendly data.

        The law is :data:`EXPORTED_LAW` (the same as :class:`LinearLaw`), listed in the export's
        ``law`` entry with the matrices, operating point, motor data and options it uses.
        """
        if self.feedforward_maps is not None:
            raise ValueError(f"{self.name}: the exported law has no reference feed-forward; "
                             "export the design with feedforward off")
        if not (self.config.hover_feedforward and self.config.motor_limit):
            raise ValueError(f"{self.name}: the exported law adds the hover input and clips through the motors; "
                             "export the design with hover_feedforward and motor_limit on")
        if self.latency is not None:
            return self._export_latency()
        d = self.linear_design
        law = self.law
        return {
            **self._export_head(),
            "x_e": d.x_e.tolist(),
            "u_e": d.u_e.tolist(),
            "A_d": d.A_d.tolist(),
            "B_d": d.B_d.tolist(),
            "C_d": d.C_d.tolist(),
            "K": d.K.tolist(),
            "L": d.L.tolist(),
            "M_current": law.current_gain.tolist(),
            **self._export_tail(EXPORTED_LAW),
        }

    def _export_head(self) -> dict[str, Any]:
        """The first entries of every export: what it is and the order of its vectors."""
        return {"controller": self.name, "preset": self.preset, "Ts": float(self.design.Ts),
                "state_order": list(coords.STATE_NAMES), "input_order": list(coords.INPUT_NAMES),
                "output_order": list(coords.OUTPUT_NAMES)}

    def _export_tail(self, lines: Sequence[str]) -> dict[str, Any]:
        """The last entries of every export: the motors, the options and the law's text."""
        d, law = self.linear_design, self.law
        return {"a1": d.a1, "thrust_max": d.thrust_max, "anti_windup": law.anti_windup,
                "observer_init": law.observer_init, "observer_form": law.observer_form, "law": list(lines)}

    def _export_latency(self) -> dict[str, Any]:
        """:meth:`export` of a design with latency: the law :data:`EXPORTED_LATENCY_LAW` on its latency model."""
        d = self.linear_design
        mdl = d.model
        m = coords.NU
        return {
            **self._export_head(),
            "latency": dataclasses.asdict(mdl.latency),
            "n_xi": int(mdl.n_xi),
            "n_past": int(mdl.n_z - mdl.n_xi),
            "x_e": d.x_e.tolist(),
            "u_e": d.u_e.tolist(),
            "A_d": mdl.Phi.tolist(),
            "B_d": mdl.G[:, :m].tolist(),
            "G_past": mdl.G[:, m:].tolist(),
            "C_d": mdl.C.tolist(),
            "K": d.K.tolist(),
            "L": d.L.tolist(),
            "M_current": self.law.current_gain.tolist(),
            "P_now": mdl.P_now.tolist(),
            **self._export_tail(EXPORTED_LATENCY_LAW),
        }

    def reset(self, reference: Reference) -> None:
        """Store the reference; zero the integrator; the estimate is initialised at the first step."""
        self._reference = reference
        self.law.reset()
        self._info = StepInfo()

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """Measured y (4,) at time t -> command u = [T, M] (2,) (unclipped; the plant clips)."""
        if self._reference is None:
            raise RuntimeError(f"{self.name}: step() called before reset(reference)")
        y = np.asarray(y, dtype=float)
        if y.shape != (coords.NY,):
            raise ValueError(f"{self.name}: measurement must have shape (4,), got {y.shape}")
        r = np.asarray(self._reference(t), dtype=float).reshape(N_INT)
        if self.feedforward_maps is None:
            u, log = self.law.step(r, y)
            values = {"saturated": float(log["saturated"]), "integrator_held": float(not log["integrating"])}
        else:
            x_ref, u_ff = self._reference_state(t, r)
            u, log = self.law.step(r, y, x_ref, u_ff)
            values = {"saturated": float(log["saturated"]), "integrator_held": float(not log["integrating"]),
                      "T_ff": float(u_ff[0]) if u_ff is not None else 0.0,
                      "M_ff": float(u_ff[1]) if u_ff is not None else 0.0}
        self._info = StepInfo(status=Status.OK, x_hat=log["x_hat"], x_int=log["x_int"], values=values)
        return u

    def _reference_state(self, t: float, r: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(x_ref (8,), u_ff (2,)) as deviations from the operating point, from the reference's derivatives
        at t; (None, None) when it has none (a step: the law is then the one without feed-forward).

        An axis whose derivatives are NaN (a step on that axis) contributes nothing: its position stays
        out of the reference state, as without feed-forward.
        """
        der = reference_derivatives(self._reference, t)
        if der is None:
            return None, None
        der = der.reshape(3, N_INT)
        have = ~np.isnan(der[0])
        D = np.where(have, der[:2], 0.0).reshape(-1)  # [v_x, v_y, a_x, a_y]
        F_x, F_u = self.feedforward_maps
        x_ref = F_x @ D
        x_ref[:N_INT] = np.where(have, r - self.linear_design.x_e[:N_INT], 0.0)
        return x_ref, F_u @ D


def linear_design(design: DesignModel, K: np.ndarray, L: np.ndarray) -> LinearDesign:
    """Bundle gains with the design model's discrete linearization, operating point and motor data."""
    lin = design.linear
    return LinearDesign(
        A_d=np.asarray(lin.A_d, float), B_d=np.asarray(lin.B_d, float), C_d=np.asarray(lin.C_d, float),
        K=np.asarray(K, float), L=np.asarray(L, float), u_e=np.asarray(lin.u_e, float),
        x_e=np.asarray(lin.x_e, float), a1=float(design.params.a1), thrust_max=float(design.params.thrust_max),
    )
