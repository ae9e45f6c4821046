"""The feedback law of each controller family about hover, for the margins.

- A controller with a ``feedback_law()`` method (pole placement, LQR: their observer, integrators and
  gain, with the latency model when they have one) gives its own.
- The NMPC has no fixed gain; near hover, with no bound active, its real-time iteration solves the
  unconstrained finite-horizon LQ problem of its settings (horizon N, weights Q, R, terminal
  gamma Q) on its model, whose first-stage gain is :func:`~uavrig.margins.nmpc_hover_gain` on the
  hover linearization of its analytic model; its EKF is, at hover, the steady-state Kalman filter
  of the same covariances (Q of the EKF settings, R), feeding back the filtered estimate. The
  controller itself is not built (that compiles its solver): its settings are read and checked.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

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


#: NMPC settings the hover law leaves out: a preset with any of them on is refused, not misreported.
NMPC_UNMODELLED: tuple[str, ...] = ("latency", "offset_free", "rate_weight")


def _is_on(value: Any) -> bool:
    """Whether an NMPC addition's setting is on (a non-empty latency, true, a non-zero rate weight)."""
    if isinstance(value, Mapping):
        return any(float(v or 0.0) > 0.0 for v in value.values())
    if isinstance(value, (list, tuple)):
        return any(float(v) != 0.0 for v in value)
    return bool(value)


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
        unmodelled = [k for k in NMPC_UNMODELLED if _is_on(settings.get(k))]
        if unmodelled:
            raise ValueError(
                f"nmpc: the margins' hover law (the horizon's LQ gain on the 8-state model) does not model "
                f"{', '.join(unmodelled)}, which preset '{name}' turns on: its margins would be another "
                "design's (docs/robust.md)")
        return name, nmpc_feedback_law(design, settings), (
            "unconstrained hover gain of the horizon (finite-horizon LQ) on the steady-state EKF")
    raise ValueError(f"controller '{cls.name}' has no linear feedback law to analyse (no feedback_law() method)")
