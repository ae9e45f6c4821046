"""Nonlinear MPC (thesis sec. 2.10.1, eq. 61-67) with an EKF, solved as a real-time iteration.

Per sample: feedback (the EKF's estimate from y_k, one HPIPM QP on the data prepared during the
previous sample, the plan's first input), then the preparation of the next sample's QP (the EKF's
prediction with the input the motors will give, the plan shifted one stage, the linearization).
A failed QP or a late input falls back to the previous plan's next input (Status.FALLBACK). The
formulation, the time budget, the logged values and the measurements are in docs/nmpc.md.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from uavrig.controllers._linear import check_keys

from uavrig import coords, validate
from uavrig.controller import STEP_PATHS, TRUTH_LABEL, Controller, DesignModel, Reference, Status, StepInfo
from uavrig.nmpc.augment import Augmentation, Latency
from uavrig.nmpc.direct import DirectRTI, shim_library
from uavrig.nmpc.ekf import EKF, EKFSettings
from uavrig.nmpc.ocp import OCP, Q_THESIS, R_THESIS, OCPSettings, QPResult, qp_status_text
from uavrig.nmpc.rti import FusedRTI
from uavrig.timegrid import same_time

ESTIMATORS: tuple[str, ...] = ("ekf", "truth")
#: The most SQP iterations a step may take (Gauss-Newton converges in a few; more is a typo, not a design).
MAX_SQP_ITERATIONS = 100
#: ``direct``: HPIPM's C API and the compiled code on numpy buffers (:mod:`uavrig.nmpc.direct`) for
#: every sample after a run's first, with either estimator, any number of SQP iterations and every
#: HPIPM option CasADi accepts, wherever a C compiler is (else the fused or CasADi path, with one
#: warning); ``casadi``: CasADi's HPIPM interface throughout. The path that ran each sample is the
#: value ``step_path`` (:data:`uavrig.controller.STEP_PATHS`).
QP_INTERFACES: tuple[str, ...] = ("direct", "casadi")
_COMMON: dict[str, Any] = {"R": list(R_THESIS), "gamma": 20.0, "input_set": "box"}
PRESETS: dict[str, dict[str, Any]] = {
    # eq. 66
    "n4": {"N": 4, "Q": list(Q_THESIS), **_COMMON},
    "n8": {"N": 8, "Q": list(Q_THESIS), **_COMMON},
    "n30": {"N": 30, "Q": list(Q_THESIS), **_COMMON},
    # eq. 67
    "q1": {"N": 12, "Q": [15, 15, 10, 10, 10, 10, 10, 10], **_COMMON},
    "q2": {"N": 12, "Q": [40, 40, 40, 40, 10, 10, 10, 10], **_COMMON},
    "q3": {"N": 12, "Q": [80, 80, 200, 200, 20, 20, 20, 20], **_COMMON},
    # for the real rig (docs/nmpc.md, "Offset-free NMPC on a late rig"): n30's weights in the motor
    # polytope, the lab's delays, a 30 ms motor lag, input disturbances and a motor-rate penalty
    "robust": {"N": 30, "Q": list(Q_THESIS), "R": list(R_THESIS), "gamma": 20.0, "input_set": "motors",
               "latency": {"motor_tau": 0.03, "command_delay": 0.01, "measurement_delay": 0.01},
               "offset_free": True, "rate_weight": [0.1, 5.0]},
}

_EKF_OWNER = "nmpc: ekf"
_LATENCY_OWNER = "nmpc: latency"
#: The keys of the ``latency`` setting (the fields of :class:`~uavrig.nmpc.augment.Latency`).
_LATENCY_KEYS: tuple[str, ...] = validate.setting_names(Latency)

_warned: set[str] = set()


def _warn_once(message: str) -> None:
    """A UserWarning, once per process for each text (a sweep builds many controllers)."""
    if message not in _warned:
        _warned.add(message)
        warnings.warn(message, UserWarning, stacklevel=4)


class _LatencySetting(validate.Spec):
    """The NMPC's ``latency`` setting: a mapping (checked by :class:`~uavrig.nmpc.augment.Latency`), null
    or ``off`` (none: an empty mapping), or ``scenario`` (the values the scenario declares, taken when
    the controller is built on its design).
    """

    expect = ("a mapping with keys among motor_tau, command_delay, measurement_delay (seconds), null, 'off' "
              "or 'scenario'")

    def check(self, value: Any, path: str = "") -> dict[str, Any] | str:
        """The mapping as a dict ({} for none), or ``"scenario"``."""
        if value is None or value is False or value == "off":
            return {}
        if value == "scenario":
            return "scenario"
        if not isinstance(value, Mapping):
            raise self.fail(path, value)
        return dict(value)


class _AnyMapping(validate.Spec):
    """A mapping of anything (HPIPM's own options are checked by CasADi)."""

    expect = "a mapping"

    def check(self, value: Any, path: str = "") -> dict[str, Any]:
        """The mapping as a dict."""
        if not isinstance(value, Mapping):
            raise self.fail(path, value)
        return dict(value)


@dataclass(frozen=True, kw_only=True)
class ControllerSettings:
    """The NMPC's settings beyond the OCP's (:class:`~uavrig.nmpc.ocp.OCPSettings`), limits declared once."""

    estimator: str = validate.setting("ekf", validate.Choice(ESTIMATORS))
    budget_fraction: float = validate.setting(0.8, validate.Number(lo=0, lo_open=True, what="of Ts"))
    sqp_iterations: int = validate.setting(1, validate.Integer(lo=1, hi=MAX_SQP_ITERATIONS))
    sqp_tol: float = validate.setting(1e-6, validate.Number(lo=0, lo_open=True))
    compile: bool = validate.setting(True, validate.Boolean())
    parametric: bool = validate.setting(True, validate.Boolean())
    qp_interface: str = validate.setting("direct", validate.Choice(QP_INTERFACES))
    qp_options: dict[str, Any] = validate.setting(spec=_AnyMapping(), default_factory=dict)
    ekf: dict[str, Any] = validate.setting(spec=_AnyMapping(), default_factory=dict)
    latency: dict[str, Any] | str = validate.setting(spec=_LatencySetting(), default_factory=dict)
    offset_free: bool = validate.setting(False, validate.Boolean())
    rate_weight: tuple[float, ...] = validate.setting(
        (0.0, 0.0), validate.ListOf(validate.Number(lo=0), length=2, what="finite numbers >= 0")
    )

    def __post_init__(self) -> None:
        validate.check_fields(self, owner="nmpc")


#: The settings the OCP takes from the user (its sample period is the design's).
_OCP_KEYS: tuple[str, ...] = tuple(k for k in validate.setting_names(OCPSettings) if k != "Ts")
_OWN_KEYS: tuple[str, ...] = validate.setting_names(ControllerSettings)


class NMPCController(Controller):
    """Nonlinear MPC of eq. 65 on the analytic model, RTI with HPIPM, EKF estimator.

    Settings (preset values merged with overrides):
        N: Horizon. Q: State weight diagonal (8). R: Input weight diagonal (2). gamma: P_T = gamma Q.
        input_set: ``box`` (|T| <= 35 N, |M| <= 1 N m, eq. 64) or ``motors`` (0..thrust_max each).
        substeps: RK4 steps per Ts (2). x_max, T_max, M_max: bounds (eq. 64).
        estimator: ``ekf`` (default) or ``truth`` (the true state: for studies only).
        budget_fraction: Time budget per step as a fraction of Ts (0.8).
        sqp_iterations: Gauss-Newton SQP iterations per step (1: real-time iteration).
        sqp_tol: Stop iterating when max |dw| is below this.
        compile: Compile the OCP functions to C (cached); False runs them uncompiled.
        qp_interface: ``direct`` (default: HPIPM's C API with its workspace made once, and the compiled
            functions on numpy buffers) or ``casadi`` (CasADi's HPIPM interface); see :attr:`path`.
        parametric: The rig parameters as a runtime input of the compiled functions (True, default:
            one library serves every parameter set of the same structure, so a sweep over the
            parameters compiles once); False folds them into the code as constants.
        qp_options: HPIPM options (for example ``{"iter_max": 30}``).
        ekf: EKF tuning, keys Q (8), R (4), p0_velocity, Q_disturbance, p0_disturbance, Q_lag (see
            :mod:`uavrig.nmpc.ekf`).
        latency: The rig's latency the model includes: ``motor_tau``, ``command_delay``,
            ``measurement_delay`` [s] (0 each: none), or ``scenario`` (the nominal values the scenario
            declares for its rig); see :mod:`uavrig.nmpc.augment`.
        offset_free: Input disturbances [d_T, d_M] in the EKF and the steady-state target that cancels
            them (False).
        rate_weight: The motor-rate penalty's diagonal on [T, M] per sample ([0, 0]: off).
    """

    name: ClassVar[str] = "nmpc"
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = PRESETS
    default_preset: ClassVar[str] = "n30"
    #: Prepare the next sample's QP after each step (the real-time iteration); off for the baseline.
    _prepares: ClassVar[bool] = True
    description: ClassVar[str] = ("nonlinear MPC over N samples with input and state bounds (thesis eq. 65), "
                                  "RTI + HPIPM, EKF estimator")

    @classmethod
    def _checked(
        cls, settings: Mapping[str, Any], Ts: float, declared: Mapping[str, float] | None | str = "unknown"
    ) -> tuple[Any, OCPSettings, EKFSettings, Augmentation]:
        """(own settings, OCPSettings, EKFSettings, the model's additions) from the merged settings;
        ValueError naming a bad key.

        ``declared`` is the design's latency (:attr:`~uavrig.controller.DesignModel.latency`) that
        ``latency: scenario`` takes; ``"unknown"`` (settings checked without a design) checks the rest.
        """
        check_keys(settings, (*_OCP_KEYS, *_OWN_KEYS), cls.name)
        own = validate.settings_from(
            ControllerSettings, {k: v for k, v in settings.items() if k in _OWN_KEYS}, owner=cls.name
        )
        ocp_settings = validate.settings_from(
            OCPSettings, {k: v for k, v in settings.items() if k in _OCP_KEYS}, owner=cls.name, Ts=Ts
        )
        ekf_settings = validate.settings_from(
            EKFSettings, own.ekf, owner=_EKF_OWNER, Ts=Ts, substeps=ocp_settings.substeps
        )
        values = own.latency
        if values == "scenario":
            if declared is None:
                raise ValueError(f"{cls.name}: setting 'latency': 'scenario' needs a scenario's latency, and this "
                                 "design has none (give the values: motor_tau, command_delay, measurement_delay)")
            values = {} if declared == "unknown" else {k: float(declared.get(k, 0.0)) for k in _LATENCY_KEYS}
        latency = validate.settings_from(Latency, values, owner=_LATENCY_OWNER)
        aug = Augmentation(latency, own.offset_free, (float(own.rate_weight[0]), float(own.rate_weight[1])), Ts)
        if (aug.active or own.latency == "scenario") and own.estimator == "truth":
            raise ValueError("nmpc: estimator 'truth' takes none of latency, offset_free, rate_weight "
                             "(they live in the EKF's model)")
        return own, ocp_settings, ekf_settings, aug

    @classmethod
    def augmentation(cls, settings: Mapping[str, Any], design: DesignModel) -> Augmentation:
        """The model's additions the merged ``settings`` give on ``design`` (``.active`` False: none)."""
        return cls._checked(dict(settings), design.Ts, design.latency)[3]

    @classmethod
    def check_settings(cls, settings: Mapping[str, Any], *, Ts: float) -> None:
        """The settings checked without a design (so ``--set N=true`` is refused at once)."""
        cls._checked(dict(settings), Ts)

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        super().__init__(design, settings)
        own, self.ocp_settings, ekf_settings, aug = self._checked(self.settings, design.Ts, design.latency)
        #: The model's additions (:mod:`uavrig.nmpc.augment`), None when all are off (eq. 65 as printed).
        self.aug: Augmentation | None = aug if aug.active else None
        #: The OCP's stage k is the plant's state at t + command delay + k Ts (with the delays modelled).
        self.reference_shift = aug.latency.command_delay if self.aug is not None else 0.0
        self.config = own
        self.estimator: str = own.estimator
        self.budget_s = own.budget_fraction * design.Ts
        self.sqp_iterations = own.sqp_iterations
        self.sqp_tol = own.sqp_tol
        p = design.params
        self.ocp = OCP(p, self.ocp_settings, compile=own.compile, parametric=own.parametric,
                       qp_options=own.qp_options, aug=self.aug)
        self.ekf = EKF(p, ekf_settings, compile=own.compile, parametric=own.parametric, aug=self.aug)
        self._zero_step = ca.DM.zeros(self.ocp.nw)
        self._fused, self._direct, why = self._build_paths(own)
        #: The execution path of the steps after a run's first (``uavrig.controller.STEP_PATHS``):
        #: ``direct``, ``fused`` or ``casadi``; :attr:`path_note` says why it is not ``direct``.
        self.path = "direct" if self._direct is not None else ("fused" if self._fused is not None else "casadi")
        self.path_note = why
        if why and own.qp_interface == "direct" and own.compile and self._prepares:  # not the user's own choice
            _warn_once(f"nmpc: the {self.path} path runs instead of the direct one: {why}")
        self._direct_live = False  # the estimate, the plan and the prepared QP are in the direct buffers
        self._direct_next = math.nan  # the time they were prepared for
        self._leave_state: tuple[Any, Any] | None = None
        self.wants_true_state = self.estimator == "truth"
        self.estimator_label = TRUTH_LABEL if self.wants_true_state else "EKF on the analytic model"
        self._x_true: np.ndarray | None = None
        self._x_max = np.array(self.ocp_settings.x_max)
        self._reference: Reference | None = None
        self._guess: Any = None  # the shifted plan (casadi DM (nw, 1)): the next QP's warm start
        # (time, reference vector, warm start, QP data) prepared for the next sample
        self._prepared: tuple[float, np.ndarray, Any, tuple[Any, ...]] | None = None
        self._a1, self._thrust_max = p.a1, p.thrust_max
        self._warmed = False  # the first reset warms the solver and the compiled functions up
        #: What the warm-up raised ('' when it ran through); the run's own first step meets it again.
        self.warm_up_error = ""
        self.failures = 0
        self.overruns = 0

    def _build_paths(self, own: Any) -> tuple[FusedRTI | None, DirectRTI | None, str]:
        """The fused functions and the direct path this set-up can have, and why not the direct one ('' if it can)."""
        if not self._prepares:
            return None, None, "this controller prepares no QP between samples"
        ekf = self.ekf if self.estimator == "ekf" else None
        sqp = self.sqp_iterations > 1
        lib = shim_library() if own.compile and own.qp_interface == "direct" else None
        if own.qp_interface != "direct":
            why = "qp_interface is 'casadi'"
        elif not own.compile:
            why = "compile is off"
        elif lib is None:
            why = "no C compiler, or HPIPM's shim did not build"
        else:
            fused = FusedRTI(self.ocp, ekf, compile=True, sqp=sqp)
            if fused.library is not None:
                return fused, DirectRTI(fused, lib, own.qp_options), ""
            why = "the fused functions did not compile"
        # without the direct path the fused one serves the EKF's real-time iteration only
        fused = FusedRTI(self.ocp, self.ekf, compile=own.compile) if ekf is not None and not sqp else None
        return fused, None, why

    # ----- interface -----
    def reset(self, reference: Reference) -> None:
        """Prepare a run tracking ``reference``: forget the plan and the estimate, zero the counters.

        The first reset of a controller also warms it up (:meth:`_warm_up`), so that the run's first
        samples do not pay the solver's and the compiled functions' one-time set-up.
        """
        if not self._warmed:
            self._warmed = True
            self._warm_up(reference)
        self._reset_state(reference)

    def _warm_up(self, reference: Reference) -> None:
        """Two throw-away steps (the first through CasADi, the second entering the direct path) at rest
        under the reference's first point, then everything they changed is reset.

        The first call of each compiled function and of the QP solver allocates and initialises what
        it keeps (a large part of the first step's time: docs/nmpc.md); a real-time controller does that before its
        loop starts. The run that follows is the same bit for bit as without it (tested). An error
        here is left for the run's own first step to raise, with its context.
        """
        self._reset_state(reference)
        try:
            r0 = np.asarray(reference(0.0), dtype=float).reshape(2)
            y = np.array([r0[0], r0[1], 0.0, 0.0])
            if self.estimator == "truth":
                self.observe_true_state(np.concatenate([y, np.zeros(4)]))
            self.step(0.0, y)
            if self.estimator == "truth":
                self.observe_true_state(np.concatenate([y, np.zeros(4)]))
            self.step(self.design.Ts, y)
        except Exception as exc:  # noqa: BLE001 - the run's first step raises it again, with its context
            self.warm_up_error = f"{type(exc).__name__}: {exc}"

    def _reset_state(self, reference: Reference) -> None:
        self._reference = reference
        self._guess = None
        self._prepared = None
        self._x_true = None
        self._direct_live = False
        self.ekf.reset()
        self.failures = 0
        self.overruns = 0
        self._info = StepInfo()

    def close(self) -> None:
        """Free the direct path's C memory (HPIPM's workspace); later steps use CasADi's interface."""
        if self._direct is not None:
            if self._direct_live:
                self._leave_direct()
            self._direct.close()
            self._direct, self._direct_live = None, False

    def observe_true_state(self, x: np.ndarray) -> None:
        """The true state (8,) of this sample (called by the loop before :meth:`step` when ``estimator: truth``)."""
        self._x_true = np.array(x, dtype=float)

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """One sample: outputs y (4,) at time t [s] -> input u = [T, M] (2,).

        Feedback first (estimate, one QP on the data prepared during the previous sample, the input),
        then the preparation of the next sample's QP (EKF prediction, shift, linearization). The
        path that runs it (:attr:`path` once a run has started) is logged as ``step_path``.
        """
        if self._reference is None:
            raise RuntimeError("nmpc: step() called before reset(reference)")
        c_start = time.thread_time()  # CPU clock read outside the timed phases (a system call)
        t_start = time.perf_counter()
        if self._direct_live:
            if same_time(self._direct_next, t):
                return self._step_direct(t, y, c_start, t_start)
            self._leave_direct()
        prepared = self._prepared
        if self._fused is not None and prepared is not None and self._has_estimate() and same_time(prepared[0], t):
            if self._direct is not None:
                self._enter_direct(prepared)
                return self._step_direct(t, y, c_start, t_start)
            return self._step_fused(t, y, prepared, c_start, t_start)
        return self._step_general(t, y, c_start, t_start)

    def _has_estimate(self) -> bool:
        """Whether the state to start from is there: the EKF's prediction, or (truth) always."""
        return self.estimator == "truth" or self.ekf.x_dm is not None

    def _enter_direct(self, prepared: tuple[Any, ...]) -> None:
        """The estimate, the plan and the prepared QP into the direct path's buffers."""
        assert self._direct is not None
        _, r, guess, data = prepared
        x, P = (None, None) if self._direct.truth else (self.ekf.x_dm, self.ekf.P_dm)
        self._direct.load(x, P, guess, r, data)
        self._prepared, self._direct_live = None, True

    def _take_true_state(self) -> np.ndarray:
        """The true state given for this sample (``estimator: truth``), used once."""
        if self._x_true is None:
            raise RuntimeError("nmpc: estimator 'truth' needs observe_true_state(x) before each step")
        x, self._x_true = self._x_true, None
        return x

    def _estimate(self, y: np.ndarray) -> tuple[Any, np.ndarray]:
        """The state the QP starts from (as passed to the OCP) and the plant's state estimate (numpy (8,)).

        With the model's additions the OCP starts from the state predicted through the commands in
        flight (:meth:`uavrig.nmpc.ekf.EKF.ocp_state_dm`); the estimate is the filter's first 8 entries.
        """
        if self.estimator == "truth":
            x_hat = self._take_true_state()
            return x_hat, x_hat
        x0 = self.ekf.update_dm(y)
        x_hat = np.array(x0.nonzeros())  # nonzeros(): a tenth of full()'s time for a dense vector
        if self.aug is not None:
            return self.ekf.ocp_state_dm(), x_hat[: coords.NX]
        return x0, x_hat

    def _problem(self, t: float, x0: Any) -> tuple[Any, Any, tuple[Any, ...]]:
        """(reference vector, warm start, QP data) for the sample at t from the OCP's first state x0: the
        prepared ones, or made now.
        """
        prepared, self._prepared = self._prepared, None
        if prepared is not None and same_time(prepared[0], t):
            _, r, guess, data = prepared
            return r, guess, data
        # first sample, or not at the time the preparation was made for: prepare now
        assert self._reference is not None
        ocp = self.ocp
        r = ocp.reference_vector(self._reference, t + self.reference_shift)
        guess = ca.DM(ocp.initial_guess(np.array(ca.DM(x0).nonzeros()))) if self._guess is None else self._guess
        ocp.set_disturbance(self.ekf.disturbance())
        return r, guess, ocp.prepare(guess, r)

    def _guarded_solve(
        self, x0: Any, r: Any, guess: Any, data: tuple[Any, ...]
    ) -> tuple[bool, Any, int, int, str, float]:
        """:meth:`_solve`, any solver error turned into a failed step (the fallback, not a crash)."""
        try:
            return self._solve(x0, r, guess, data)
        except Exception as exc:  # noqa: BLE001 - any solver error must end in the fallback, not a crash
            return True, guess, 0, 0, f"solver raised {type(exc).__name__}: {exc}", math.nan

    def _input_from(self, plan: Any) -> np.ndarray:
        """The plan's first input u = [T, M] (2,), its decision input clipped to the bounds (QP round-off only)."""
        ocp = self.ocp
        v = np.clip(np.array(plan[ocp.nx : ocp.nx + 2].nonzeros()), ocp.v_lo, ocp.v_hi)
        return ocp.G @ v

    def _prepare_next(self, t: float, plan: Any, r: Any) -> float:
        """The next sample's preparation from the applied plan (or just the shift); returns the plan's cost."""
        ocp = self.ocp
        if not self._prepares:
            cost, self._guess = ocp.cost(plan, r), ca.DM(ocp.shift(plan))
            return cost
        assert self._reference is not None
        t_next = t + self.design.Ts
        # as a CasADi matrix once: it is passed twice (here and as the next sample's r), and each
        # numpy argument of a CasADi function is converted on every call (10-40 us for this size)
        r_next = ca.DM(ocp.reference_vector(self._reference, t_next + self.reference_shift))
        ocp.set_disturbance(self.ekf.disturbance())
        cost, self._guess, data_next = ocp.shift_prepare(plan, r, r_next)
        self._prepared = (t_next, r_next, self._guess, data_next)
        return cost

    def _step_general(self, t: float, y: np.ndarray, c_start: float, t_start: float) -> np.ndarray:
        """:meth:`step` through the separate functions and CasADi's QP interface.

        The first sample of a run, and every sample of a set-up without the fused functions.
        """
        x0, x_hat = self._estimate(y)
        r, guess, data = self._problem(t, x0)
        t0 = time.perf_counter()
        failed, w, iterations, qp_iters, message, qp_time = self._guarded_solve(x0, r, guess, data)
        feedback_time, overrun, status, message = self._feedback_done(t_start, failed, message)
        # on a fallback, the next input of the previous plan: the first input of the shifted plan
        # (with no plan yet, the initial guess's hover input)
        plan = guess if status is Status.FALLBACK else w
        u = self._input_from(plan)
        t1 = time.perf_counter()
        if self.estimator == "ekf":
            self.ekf.predict_dm(coords.clip_motors(u, self._a1, self._thrust_max)[1])
        t2 = time.perf_counter()
        cost = self._prepare_next(t, plan, r)
        t_end = time.perf_counter()
        cpu = time.thread_time() - c_start
        self._log(status, x_hat, t1 - t0 + (t_end - t2 if self._prepares else 0.0), cpu, t_end - t_start,
                  feedback_time, qp_time, iterations, qp_iters, failed, overrun, cost, message, path="casadi")
        return u

    def _step_fused(self, t: float, y: np.ndarray, prepared: tuple[Any, ...], c_start: float, t_start: float) -> Any:
        """:meth:`step` on prepared data with the EKF: the work around the QP in two compiled calls.

        The same sequence as the general path (estimate, QP, the input or the fallback, prediction,
        preparation), with the EKF update and the x_0 bounds in one call and the input, the
        prediction and the next preparation in another (:class:`uavrig.nmpc.rti.FusedRTI`).
        """
        fused = self._fused
        assert fused is not None
        _, r, guess, data = prepared
        self._prepared = None
        x0, qdata = fused.feedback_in(y, data, guess)
        x_hat = np.array(x0.nonzeros())[: coords.NX]
        t0 = time.perf_counter()
        try:
            res = self._qp(qdata, guess, x0)
            failed, dx, iterations, qp_iters, qp_time = not res.ok, res.step, 1, res.qp_iterations, res.qp_time_s
            message = "" if res.ok else f"QP failed: {res.status or 'non-finite step'}"
        except Exception as exc:  # noqa: BLE001 - any solver error must end in the fallback, not a crash
            failed, dx, iterations, qp_iters, qp_time = True, self._zero_step, 0, 0, math.nan
            message = f"solver raised {type(exc).__name__}: {exc}"
        feedback_time, overrun, status, message = self._feedback_done(t_start, failed, message)
        t_next = t + self.design.Ts
        r_next = ca.DM(self.ocp.reference_vector(self._reference, t_next + self.reference_shift))  # converted once
        u_dm, cost, self._guess, data_next = fused.advance(guess, dx, status is Status.OK, r, r_next)
        self._prepared = (t_next, r_next, self._guess, data_next)
        u = np.array(u_dm.nonzeros())
        t_end = time.perf_counter()
        cpu = time.thread_time() - c_start
        self._log(status, x_hat, t_end - t0, cpu, t_end - t_start, feedback_time, qp_time, iterations, qp_iters,
                  failed, overrun, cost, message, path="fused")
        return u

    def _step_direct(self, t: float, y: np.ndarray, c_start: float, t_start: float) -> np.ndarray:
        """:meth:`step` on the direct buffers (:class:`uavrig.nmpc.direct.DirectRTI`): the same sequence."""
        d = self._direct
        assert d is not None and self._reference is not None
        x_hat = d.set_state(self._take_true_state()) if d.truth else d.update(y)
        t0 = time.perf_counter()
        try:
            failed, iterations, qp_iters, message = self._direct_iterations(d)
            qp_time = time.perf_counter() - t0
        except Exception as exc:  # noqa: BLE001 - any solver error must end in the fallback, not a crash
            failed, iterations, qp_iters, qp_time = True, 0, 0, math.nan
            message = f"solver raised {type(exc).__name__}: {exc}"
        feedback_time, overrun, status, message = self._feedback_done(t_start, failed, message)
        t_next = t + self.design.Ts
        r_next = self.ocp.reference_vector(self._reference, t_next + self.reference_shift)
        u, cost = d.advance(status is Status.OK, r_next)
        self._direct_next = t_next
        t_end = time.perf_counter()
        cpu = time.thread_time() - c_start
        self._log(status, x_hat, t_end - t0, cpu, t_end - t_start, feedback_time, qp_time, iterations, qp_iters,
                  failed, overrun, cost, message, path="direct")
        return u

    def _direct_iterations(self, d: DirectRTI) -> tuple[bool, int, int, str]:
        """The SQP iterations on the direct buffers: (failed, iterations, QP iterations, message)."""
        qp_iters = 0
        for i in range(self.sqp_iterations):
            if i:
                d.next_iteration()
            code, n = d.solve_qp()
            qp_iters += n
            if code != 0 or not d.step_is_finite():
                return True, i + 1, qp_iters, f"QP failed: {qp_status_text(code) if code else 'non-finite step'}"
            if self.sqp_iterations > 1 and float(np.max(np.abs(d.dw))) < self.sqp_tol:
                break
        return False, i + 1, qp_iters, ""

    def _leave_direct(self) -> None:
        """The state of the direct buffers back into the EKF and the prepared data (CasADi matrices)."""
        assert self._direct is not None
        x, P, w, r, data = self._direct.export()
        self._leave_state = (x, w)  # what was handed back (kept for inspection)
        if not self._direct.truth:
            self.ekf.x_dm, self.ekf.P_dm = x, P
        self._guess = w
        self._prepared = (self._direct_next, r, w, data)
        self._direct_live = False

    def _feedback_done(self, t_start: float, failed: bool, message: str) -> tuple[float, bool, Status, str]:
        """At the end of the feedback phase: its latency [s], whether it overran the budget, the status, the message."""
        feedback_time = time.perf_counter() - t_start
        overrun = feedback_time > self.budget_s
        status, message = self._outcome(failed, overrun, message)
        return feedback_time, overrun, status, message

    def _outcome(self, failed: bool, overrun: bool, message: str) -> tuple[Status, str]:
        """The step's status and message, the failure and overrun counters updated."""
        if not (failed or overrun):
            return Status.OK, message
        if overrun and not failed:
            message = f"step took longer than the budget {1e3 * self.budget_s:.1f} ms"
        self.failures += int(failed)
        self.overruns += int(overrun)
        return Status.FALLBACK, message

    def _log(self, status: Status, x_hat: np.ndarray, solve_s: float, cpu_s: float, step_s: float,
             feedback_s: float, qp_s: float, iterations: int, qp_iters: int, failed: bool, overrun: bool,
             cost: float, message: str, *, path: str) -> None:
        """The step's :class:`StepInfo` (the values docs/nmpc.md lists); ``path`` the one that ran it."""
        excess = float(np.max(np.abs(x_hat) - self._x_max))
        self._info = StepInfo(
            status=status,
            x_hat=np.array(x_hat, dtype=float),
            values={
                "solve_time_ms": 1e3 * solve_s,
                "solve_cpu_ms": 1e3 * cpu_s,
                "step_time_ms": 1e3 * step_s,
                "feedback_time_ms": 1e3 * feedback_s,
                "qp_time_ms": 1e3 * qp_s,
                "iterations": float(iterations),
                "qp_iterations": float(qp_iters),
                "solver_failed": float(failed),
                "budget_overrun": float(overrun),
                "cost": cost if not failed else float("nan"),
                "state_bound_excess": max(excess, 0.0),
                "step_path": float(STEP_PATHS.index(path)),
                **self._disturbance_values(),
            },
            message=message,
        )

    def _disturbance_values(self) -> dict[str, float]:
        """Offset-free: the EKF's input disturbance estimate after this sample's update (d_T_hat, d_M_hat)."""
        aug = self.aug
        if aug is None or not aug.nd:
            return {}
        if self._direct_live and self._direct is not None:
            i0 = coords.NX + aug.na
            d = self._direct.x_upd[i0 : i0 + 2]
        else:
            d = self.ekf.disturbance()
        return {"d_T_hat": float(d[0]), "d_M_hat": float(d[1])}

    # ----- internals -----
    def _solve(
        self, x0: Any, r: np.ndarray, guess: Any, data: tuple[Any, ...]
    ) -> tuple[bool, Any, int, int, str, float]:
        """The OCP from x0 (8,), reference r, warm start guess (nw,) with its prepared QP data.

        Returns:
            (failed, w (nw,), SQP iterations, QP iterations, message, seconds in the QP solver).

        """
        w = guess
        iterations = qp_iters = 0
        qp_time = 0.0
        for i in range(self.sqp_iterations):
            if i:
                data = self.ocp.prepare(w, r)
            res = self._qp(self.ocp.fix_x0(data, w, x0), w, x0)
            iterations += 1
            qp_iters += res.qp_iterations
            qp_time += res.qp_time_s
            if not res.ok:
                return True, w, iterations, qp_iters, f"QP failed: {res.status or 'non-finite step'}", qp_time
            w = w + res.step
            if self.sqp_iterations > 1 and float(ca.norm_inf(res.step)) < self.sqp_tol:
                break
        return False, w, iterations, qp_iters, "", qp_time

    def _qp(self, data: tuple[Any, ...], w: Any, x0: Any) -> QPResult:
        """One SQP iteration's QP on data prepared at w with x0 already in its bounds; a seam for tests."""
        return self.ocp.qp_step(data)

    def plan(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The current (shifted) plan: predicted states (N + 1, 8) and inputs u (N, 2), or None."""
        if self._direct_live:
            assert self._direct is not None
            w = self._direct.plan
            return self.ocp.states(w)[:, : coords.NX], self.ocp.inputs(w)
        if self._guess is None:
            return None
        return self.ocp.states(self._guess)[:, : coords.NX], self.ocp.inputs(self._guess)
