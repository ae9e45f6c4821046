"""The feedback law of each controller family about hover, for the margins.

- A controller with a ``feedback_law()`` method (pole placement, LQR: their observer, integrators and
  gain, with the latency model when they have one) gives its own.
- The NMPC has no fixed gain; near hover, with no bound active, its real-time iteration solves the
  unconstrained finite-horizon LQ problem of its settings (horizon N, weights Q, R, terminal
  gamma Q) on its model, whose first-stage gain is :func:`~uavrig.margins.nmpc_hover_gain` on the
  hover linearization of its analytic model; its EKF is, at hover, the steady-state Kalman filter
  of the same covariances (Q of the EKF settings, R), feeding back the filtered estimate. The
  controller itself is not built (that compiles its solver): its settings are read and checked.
- With the NMPC's additions (``latency``, ``offset_free``, ``rate_weight``: :mod:`uavrig.nmpc.augment`)
  the law is built from the controller's own model, uncompiled (:func:`nmpc_augmented_law`): the
  augmented EKF's prediction linearized at hover (with the commands in flight as its states) and its
  steady-state Kalman gain, the OCP's first state predicted through the commands in flight, and the
  unconstrained LQ solution of the augmented OCP (its stage, its Hessian and the steady-state
  target that cancels the disturbance estimate) at the hover plan, solved in closed form; as the
  real-time iteration prepares each QP with the disturbance of the previous sample's prediction,
  the law keeps that estimate one sample as a state.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from uavrig import coords
from uavrig.controller import DesignModel, FeedbackLaw
from uavrig.margins.analysis import nmpc_hover_gain, state_feedback_law


def nmpc_feedback_law(design: DesignModel, settings: Mapping[str, Any]) -> FeedbackLaw:
    """The NMPC's hover feedback law (module docstring) for its merged ``settings`` on ``design``."""
    from uavrig import validate
    from uavrig.model.linearize import linearize
    from uavrig.nmpc.ekf import EKFSettings, default_process_noise
    from uavrig.nmpc.ocp import OCPSettings

    ocp_keys = set(validate.setting_names(OCPSettings)) - {"Ts"}
    ocp = validate.settings_from(OCPSettings, {k: v for k, v in settings.items() if k in ocp_keys},
                                 owner="nmpc", Ts=design.Ts)
    ekf = validate.settings_from(EKFSettings, dict(settings.get("ekf", {}) or {}), owner="nmpc: ekf",
                                 Ts=design.Ts, substeps=ocp.substeps)
    lin = linearize(design.params, Ts=design.Ts, source="analytic")
    A_d, B_d, C = np.asarray(lin.A_d), np.asarray(lin.B_d), np.asarray(lin.C_d)
    K = nmpc_hover_gain(A_d, B_d, np.diag(ocp.Q), np.diag(ocp.R), ocp.N, ocp.gamma)
    Q_e = np.diag(default_process_noise(design.Ts) if ekf.Q is None else np.asarray(ekf.Q, dtype=float))
    R_e = np.diag(np.asarray(ekf.R, dtype=float))
    import control

    L, _, _ = control.dlqe(A_d, np.eye(A_d.shape[0]), C, Q_e, R_e)  # predictor form, as the linear designs'
    L = np.asarray(L, dtype=float)
    return state_feedback_law(A_d, B_d, C, K, L, design.Ts, current=True)


def _jacobians(fn: Any, out: int, point: list[Any], wrt: tuple[int, ...]) -> list[np.ndarray]:
    """The Jacobians of output ``out`` of the CasADi function ``fn`` at ``point``, by each argument in ``wrt``."""
    import casadi as ca

    syms = [ca.SX.sym(f"a{i}", ca.DM(a).shape[0], ca.DM(a).shape[1]) for i, a in enumerate(point)]
    y = fn.call(syms)[out]
    jac = ca.Function("uavrig_hover_jacobians", syms, [ca.jacobian(y, syms[i]) for i in wrt])
    return [np.array(j) for j in jac(*point)] if len(wrt) > 1 else [np.array(jac(*point))]


def ocp_hover_gains(ocp: Any, x0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Kx, Kd): the augmented OCP's first decision's change dv_0 = Kx dx_0 + Kd dd about the plan held at
    (x0, v0), unconstrained (the QP's bounds inactive), in closed form (its KKT system).

    The OCP: min 0.5 (w - w_ref(d))' H (w - w_ref(d)) over w = [x_0, v_0, ..., x_N] with x_0 given and
    x_{k+1} = F_d(x_k, v_k, d), linearized at the held plan; ``w_ref`` holds the steady-state target,
    which moves with the disturbance estimate d (offset-free).
    """
    import casadi as ca

    N, nx, nv = ocp.N, ocp.nx, 2
    n = nx + nv
    nw = ocp.nw
    A, B, Bd = _jacobians(ocp.F_d, 0, [x0, v0, np.zeros(2)], (0, 1, 2))
    H = np.array(ca.densify(ocp.H))
    r = np.zeros(2 * (N + 1))
    d_saved = ocp.disturbance
    try:
        ocp.set_disturbance(np.zeros(2))
        w_ref0 = ocp.w_reference(r)
        Wd = np.zeros((nw, 2))
        for i in range(2):
            ocp.set_disturbance(np.eye(2)[i])
            Wd[:, i] = ocp.w_reference(r) - w_ref0  # the target is linear in d
    finally:
        ocp.set_disturbance(d_saved)
    m = (N + 1) * nx
    E = np.zeros((m, nw))
    E[:nx, :nx] = np.eye(nx)
    for k in range(N):
        rows = slice((k + 1) * nx, (k + 2) * nx)
        E[rows, (k + 1) * n : (k + 1) * n + nx] = np.eye(nx)
        E[rows, k * n : k * n + nx] = -A
        E[rows, k * n + nx : k * n + n] = -B
    kkt = np.block([[H, E.T], [E, np.zeros((m, m))]])
    rhs = np.zeros((nw + m, nx + 2))
    rhs[nw : nw + nx, :nx] = np.eye(nx)  # dx_0
    rhs[:nw, nx:] = H @ Wd  # the target's move with d
    rhs[nw + nx :, nx:] = np.tile(Bd, (N, 1))  # d in every stage's prediction
    sol = np.linalg.solve(kkt, rhs)
    dv0 = sol[nx : nx + nv, :]
    return dv0[:, :nx], dv0[:, nx:]


def nmpc_augmented_law(design: DesignModel, settings: Mapping[str, Any]) -> FeedbackLaw:
    """The NMPC's hover law with its additions (module docstring), from the controller's own model.

    Raises:
        ValueError: a setting the controller refuses (its own message), or a model whose hover is not
            a fixed point of its prediction (the law would be about another point).

    """
    import scipy.linalg

    from uavrig.controllers.nmpc import NMPCController

    ctrl = NMPCController(design, {**dict(settings), "compile": False, "qp_interface": "casadi"})
    try:
        aug, ekf, ocp = ctrl.aug, ctrl.ekf, ctrl.ocp
        assert aug is not None
        _, predict_fn, x0_fn = ekf.graphs  # update, predict, the OCP's first state
        p = list(ekf.param_args)
        u_h = np.asarray(design.u_e, float)
        xe = ekf.initial_state(np.zeros(4))
        nxe = xe.size
        x_next = np.array(predict_fn(xe, np.zeros((nxe, nxe)), u_h, *p)[0]).ravel()
        if np.max(np.abs(x_next - xe)) > 1e-9 * max(1.0, float(np.max(np.abs(xe)))):
            raise ValueError("nmpc: hover is not a fixed point of the EKF's model; no hover law")
        F, G0 = _jacobians(predict_fn, 0, [xe, np.zeros((nxe, nxe)), u_h, *p], (0, 2))
        C = np.hstack([np.eye(4), np.zeros((4, nxe - 4))])
        Qe, Re = np.asarray(ekf.Q, float), np.asarray(ekf.R, float)
        P = scipy.linalg.solve_discrete_are(F.T, C.T, Qe, Re)  # the predicted covariance, steady state
        Mk = P @ C.T @ np.linalg.inv(C @ P @ C.T + Re)  # the update's (current-form) gain
        x0 = np.array(x0_fn(xe, *p)).ravel()
        (J0,) = _jacobians(x0_fn, 0, [xe, *p], (0,))
        v0 = ocp.v_from_u(u_h)
        Kx, Kd = ocp_hover_gains(ocp, x0, v0)
        Gm = np.asarray(ocp.G, float)
        # xi = [x_e; d_prev]: d_prev, the disturbance this sample's QP was prepared with (the prediction's)
        nd, i0 = aug.nd, coords.NX + aug.na
        Sd = np.zeros((nd, nxe))
        Sd[:, i0 : i0 + nd] = np.eye(nd)
        n = nxe + nd
        Phi = np.zeros((n, n))
        Phi[:nxe, :nxe] = F
        Phi[nxe:, :nxe] = Sd
        L = np.vstack([F @ Mk, Sd @ Mk])
        M = np.vstack([Mk, np.zeros((nd, 4))])
        G = np.vstack([G0, np.zeros((nd, 2))])
        K = -np.hstack([Gm @ Kx @ J0, Gm @ Kd[:, :nd]])  # du = -K xi_hat
        return FeedbackLaw(Phi=Phi, G=G, C=np.hstack([C, np.zeros((4, nd))]), K=K, L=L, M=M, n_int=0,
                           Ts=design.Ts)
    finally:
        ctrl.close()


def feedback_law(cls: type, design: DesignModel, preset: str | None, overrides: Mapping[str, Any] | None = None
                 ) -> tuple[str, FeedbackLaw, str]:
    """(preset used, the law, how it was obtained) of controller class ``cls`` with ``preset``.

    Raises:
        ValueError: a controller with neither a ``feedback_law()`` nor the NMPC's settings.

    """
    from uavrig.registry import build_controller, resolve_settings

    name, settings = resolve_settings(cls, preset, overrides)
    if cls.implements("feedback_law"):
        ctrl = build_controller(cls, design, preset=name, settings=settings)
        return name, ctrl.feedback_law(), "the design's own law (observer, integrators, gain)"
    if getattr(cls, "name", "") == "nmpc":
        if settings.get("estimator") == "truth":
            raise ValueError("nmpc: estimator 'truth' feeds back the true state, not the measured outputs: "
                             "no output-feedback law at the plant input to analyse (use the EKF)")
        if cls.augmentation(settings, design).active:
            return name, nmpc_augmented_law(design, settings), (
                "unconstrained hover gain of the augmented horizon (finite-horizon LQ with the lag, the delays, "
                "the disturbance target and the rate penalty) on the augmented EKF in steady state")
        return name, nmpc_feedback_law(design, settings), (
            "unconstrained hover gain of the horizon (finite-horizon LQ) on the steady-state EKF")
    raise ValueError(f"controller '{cls.name}' has no linear feedback law to analyse (no feedback_law() method)")
