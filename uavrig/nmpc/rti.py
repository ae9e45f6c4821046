"""The real-time iteration's work around the QP in two compiled calls per sample.

A sample of the NMPC with its EKF is: the estimate from the measurement, the QP (HPIPM), the plan's
first input, the EKF's prediction with what the motors will give, and the next sample's
preparation (shift + linearization). Outside the QP that was five compiled calls and a dozen
CasADi/numpy operations in Python; :class:`FusedRTI` composes the OCP's and the EKF's functions
(:attr:`uavrig.nmpc.ocp.OCP.graphs`, :attr:`uavrig.nmpc.ekf.EKF.graphs`) into two, generated and
compiled into one library (cached like the others):

``rti_in(x, P, y, lbx, ubx, w[, p]) -> (x_u, P_u[, x_0], lbx_0, ubx_0)``
    the EKF update with y and the x_0 block of the prepared step bounds set to the new estimate (with
    the model's additions, :mod:`uavrig.nmpc.augment`, to the OCP's first state ``x_0`` predicted
    through the commands in flight, which rti_in gives too; that prediction takes the parameter vector
    ``p`` when parametric, else rti_in has no ``p``);

``rti_out(w, dx, ok, x, P, r, r_next[, p]) -> (u, x_p, P_p, cost, w_s, A, g, b, lbx, ubx)``
    the plan (w + dx when ``ok``, else w, the previous plan shifted: the fallback), its first input
    clipped to the input bounds and mixed (u = G v), the EKF prediction with that command mixed to
    the motors, clipped to 0..thrust_max and mixed back (:func:`uavrig.coords.clip_motors`), the
    plan's cost for r and the shifted plan with the next sample's QP data (``shift_prep``).

For the true state (``ekf`` None) the pair is ``rti_in(x, lbx, ubx, w) -> (lbx_0, ubx_0)`` and
``rti_out(w, dx, ok, r, r_next[, p]) -> (u, cost, w_s, A, g, b, lbx, ubx)`` (no EKF); with ``sqp``
a third function, ``rti_prep(w, r[, p]) -> (A, g, b, lbx, ubx)`` (the OCP's ``prep``), prepares
the QP at the plan of an SQP iteration after the first. The direct path and the C export bind
their arguments by these names (:attr:`FusedRTI.functions`).

The same numbers as the separate calls to round-off (the C compiler may fuse a multiply-add).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca

from uavrig.coords import NX, NY
from uavrig.nmpc import cache
from uavrig.nmpc.ekf import EKF
from uavrig.nmpc.ocp import NP, NV, OCP, SymbolicParams, mixer


class FusedRTI:
    """The two compiled calls around the QP of one real-time iteration sample (see the module doc).

    Args:
        ocp: The OCP (its functions' graphs are composed; parametric or not, as built).
        ekf: Its EKF (same parameters; ``parametric`` as the OCP).
        compile: Compile the two functions (cached); False runs them in CasADi's VM.

    """

    def __init__(self, ocp: OCP, ekf: EKF | None, *, compile: bool = True, sqp: bool = False) -> None:
        if ekf is not None and ocp.parametric != ekf.parametric:
            raise ValueError("FusedRTI: the OCP and the EKF must both be parametric or both not")
        if ekf is None and ocp.aug is not None:
            raise ValueError("FusedRTI: the true state has no model additions (latency, offset_free, rate_weight)")
        if ekf is not None and (ocp.aug is None) != (ekf.aug is None):
            raise ValueError("FusedRTI: the OCP and the EKF must carry the same model additions")
        self.ocp, self.ekf = ocp, ekf
        fns = self._functions()
        if sqp:  # the preparation at a new plan, for the SQP iterations after the first
            prep = ocp.graphs[1]
            args = prep.mx_in()
            fns.append(ca.Function("uavrig_nmpc_rti_prep", args, prep.call(args), prep.name_in(), prep.name_out()))
        self.compiled = False
        #: The compiled library's path (None uncompiled): :mod:`uavrig.nmpc.direct` calls it directly.
        self.library: Path | None = None
        if compile:
            s = ocp.s
            label = f"NMPC step N={ocp.N}, {s.input_set}, RK4x{s.substeps}" + (", parametric" if ocp.parametric else "")
            label += ", true state" if ekf is None else ""
            label += ", SQP" if sqp else ""
            fns, self.compiled, self.library = cache.compiled_library(fns, label=label)
        else:
            self.library = None
        #: The functions by name: ``rti_in``, ``rti_out`` and, with ``sqp``, ``rti_prep`` (module doc).
        roles = ("rti_in", "rti_out", "rti_prep")[: len(fns)]
        self.functions: dict[str, ca.Function] = dict(zip(roles, fns, strict=True))
        self.rti_in, self.rti_out = fns[:2]
        self.param_args = ocp.param_args
        #: rti_in's extra inputs: the parameter vector with the model's additions when parametric, else none.
        self.in_args = ocp.param_args if ekf is not None and ekf.aug is not None else ()
        #: The model's additions are in (:mod:`uavrig.nmpc.augment`): rti_in gives the OCP's first state x_0 too.
        self.augmented = ocp.aug is not None
        self._flag = (ca.DM(0.0), ca.DM(1.0))  # made once: a Python float is converted on every call

    def _functions(self) -> list[ca.Function]:
        ocp, ekf = self.ocp, self.ekf
        _lin, _prep, shift_prep, fix_x0 = ocp.graphs
        nw = ocp.nw
        lbx, ubx, w = ca.MX.sym("lbx", nw), ca.MX.sym("ubx", nw), ca.MX.sym("w", nw)
        pm = [ca.MX.sym("p", NP)] if ocp.parametric else []
        if ekf is None:  # the true state: x_0 fixed to it
            x = ca.MX.sym("x", NX)
            lb0, ub0 = fix_x0(lbx, ubx, w, x)
            rti_in = ca.Function("uavrig_nmpc_rti_in_truth", [x, lbx, ubx, w], [lb0, ub0],
                                 ["x", "lbx", "ubx", "w"], ["lbx_0", "ubx_0"])
        else:
            update, predict = ekf.graphs[:2]
            nxe = ekf.nx
            x, y = ca.MX.sym("x", nxe), ca.MX.sym("y", NY)
            P = ca.MX.sym("P", nxe, nxe)
            x_u, P_u = update(x, P, y)
            # with the model's additions (uavrig.nmpc.augment) the OCP starts from the state predicted
            # through the commands in flight, which takes the parameters when parametric: rti_in's input p
            aug = ekf.aug is not None
            pin_in = pm if aug else []
            x0 = ekf.graphs[2](x_u, *pin_in) if aug else x_u
            lb0, ub0 = fix_x0(lbx, ubx, w, x0)
            x0_out, x0_name = ([x0], ["x_0"]) if aug else ([], [])
            rti_in = ca.Function(
                "uavrig_nmpc_rti_in", [x, P, y, lbx, ubx, w, *pin_in], [x_u, P_u, *x0_out, lb0, ub0],
                ["x", "P", "y", "lbx", "ubx", "w", *["p"] * len(pin_in)], ["x_u", "P_u", *x0_name, "lbx_0", "ubx_0"],
            )
        dx, ok = ca.MX.sym("dx", nw), ca.MX.sym("ok")
        r, r_next = ca.MX.sym("r", 2 * (ocp.N + 1)), ca.MX.sym("r_next", 2 * (ocp.N + 1))
        plan = ca.if_else(ok, w + dx, w)  # if_else: a NaN step does not leak into the fallback plan
        nx = ocp.nx
        v = ca.fmin(ca.fmax(plan[nx : nx + NV], ca.DM(ocp.v_lo)), ca.DM(ocp.v_hi))
        if ocp.parametric:  # the mixer, the arm and the motor limit from the parameter vector
            sym = SymbolicParams(ocp.params)
            consts = ca.Function("uavrig_nmpc_mixer", [sym.sym], [mixer(sym), sym.a1, sym.thrust_max])
            G_mix, a1, t_max = consts(pm[0])
            if ocp.s.input_set == "motors":  # the bounds on v are [0, thrust_max]
                v = ca.fmin(ca.fmax(plan[nx : nx + NV], ca.DM(ocp.v_lo)), ca.vertcat(t_max, t_max))
        else:
            G_mix, a1, t_max = ca.DM(mixer(ocp.params)), ocp.params.a1, ocp.params.thrust_max
        G = G_mix if ocp.s.input_set == "motors" else ca.DM(ocp.G)
        u = ca.mtimes(G, v)
        # coords.clip_motors: the command mixed to the motors, each clipped to 0..thrust_max, mixed back
        left, right = 0.5 * (u[0] - u[1] / a1), 0.5 * (u[0] + u[1] / a1)
        clipped = ca.vertcat(ca.fmin(ca.fmax(left, 0.0), t_max), ca.fmin(ca.fmax(right, 0.0), t_max))
        u_motors = ca.mtimes(G_mix, clipped)
        if ekf is None:
            cost, w_s, *data = shift_prep(plan, r, r_next, *pm)
            return [rti_in, ca.Function(
                "uavrig_nmpc_rti_out_truth", [w, dx, ok, r, r_next, *pm], [u, cost, w_s, *data],
                ["w", "dx", "ok", "r", "r_next", *["p"] * len(pm)], ["u", "cost", "w_s", "A", "g", "b", "lbx", "ubx"],
            )]
        x_p, P_p = predict(x, P, u_motors, *pm)
        # with the additions the next preparation takes the disturbance estimate (zeros unless offset-free)
        a = ekf.aug
        d_args = [x_p[NX + a.na : NX + a.na + 2] if a.nd else ca.DM.zeros(2)] if a is not None else []
        cost, w_s, *data = shift_prep(plan, r, r_next, *pm, *d_args)
        rti_out = ca.Function(
            "uavrig_nmpc_rti_out",
            [w, dx, ok, x, P, r, r_next, *pm],
            [u, x_p, P_p, cost, w_s, *data],
            ["w", "dx", "ok", "x", "P", "r", "r_next", *["p"] * len(pm)],
            ["u", "x_p", "P_p", "cost", "w_s", "A", "g", "b", "lbx", "ubx"],
        )
        return [rti_in, rti_out]

    def feedback_in(self, y: Any, data: tuple[Any, ...], w: Any) -> tuple[ca.DM, tuple[Any, ...]]:
        """(With the EKF) its update with y (4,) and the ``data`` prepared at w with x_0 fixed: (x_u, the QP data)."""
        ekf = self.ekf
        A, g, b, lbx, ubx = data
        ekf.x_dm, ekf.P_dm, *_x0, lb0, ub0 = self.rti_in(ekf.x_dm, ekf.P_dm, y, lbx, ubx, w, *self.in_args)
        return ekf.x_dm, (A, g, b, lb0, ub0)

    def advance(self, w: Any, dx: Any, ok: bool, r: Any, r_next: Any) -> tuple[Any, float, Any, tuple[Any, ...]]:
        """The applied input and the next sample's preparation; see the module doc.

        Returns (u as a CasADi matrix (2, 1), the plan's cost for r, the shifted plan, its QP data);
        the EKF holds its prediction afterwards.
        """
        ekf = self.ekf
        u, ekf.x_dm, ekf.P_dm, cost, w_s, *data = self.rti_out(
            w, dx, self._flag[ok], ekf.x_dm, ekf.P_dm, r, r_next, *self.param_args
        )
        return u, float(cost), w_s, tuple(data)
