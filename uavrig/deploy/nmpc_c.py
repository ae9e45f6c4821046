"""The NMPC's real-time iteration as generated C: what CasADi can write, and how it does in closed loop.

One step of the real-time iteration, as the Python NMPC runs it, is: fix the initial state in the
QP prepared during the previous sample, solve that QP, take the first input of the new plan, shift
the plan one stage and prepare the next sample's QP (linearize the dynamics along the plan). Every
piece is a CasADi Function of the OCP (:mod:`uavrig.nmpc.ocp`): the preparation functions (the
discrete dynamics, their Jacobians, the cost gradient and the bounds) and the QP solver. This module
composes them into one Function,

    step(A, g, b, lbx, ubx, w, x0, r, r_next) -> (v0, w_next, A', g', b', lbx', ubx', ok)

and has CasADi generate it as C with the QP solver ``qrqp`` (CasADi's own active-set solver, the one
whose generated code needs no library at all). :func:`build` compiles it with the system compiler
into a shared library, and :class:`GeneratedRTI` runs the compiled step, so a closed loop can
compare it with the Python NMPC (tools/nmpc_c_closed_loop.py; docs/deploy.md has the figures).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from uavrig import coords

STEP_NAME = "uavrig_nmpc_step"


def step_function(ocp: Any, qp_solver: str = "qrqp", qp_options: dict[str, Any] | None = None) -> ca.Function:
    """The real-time iteration's step for ``ocp`` (an :class:`uavrig.nmpc.ocp.OCP`) as one Function.

    Inputs: the prepared QP data (A, g, b, lbx, ubx), the plan w it was prepared at (nw,), the state
    x0 (8,), this sample's reference vector r and the next sample's r_next (2 (N + 1),). Outputs: the
    first decision input v0 (2,) of the new plan (u = G v0), the shifted plan, the next sample's QP
    data, and ok (1 when the QP solver succeeded).
    """
    nw, N = ocp.nw, ocp.N
    A = ca.MX.sym("A", ocp.a_sparsity)
    g, b = ca.MX.sym("g", nw), ca.MX.sym("b", N * coords.NX)
    lbx, ubx = ca.MX.sym("lbx", nw), ca.MX.sym("ubx", nw)
    w, x0 = ca.MX.sym("w", nw), ca.MX.sym("x0", coords.NX)
    r, r_next = ca.MX.sym("r", 2 * (N + 1)), ca.MX.sym("r_next", 2 * (N + 1))
    opts: dict[str, Any] = {"error_on_fail": False, "print_iter": False, "print_header": False,
                            "print_info": False, "print_problem": False, **(qp_options or {})}
    qp = ca.conic("uavrig_nmpc_qp", qp_solver, {"h": ocp.H.sparsity(), "a": ocp.a_sparsity}, opts)
    lb0, ub0 = ocp.fix_x0_fn(lbx, ubx, w, x0)
    sol = qp(h=ocp.H, g=g, a=A, lba=b, uba=b, lbx=lb0, ubx=ub0)
    w_new = w + sol["x"]
    _cost, w_s, A1, g1, b1, lbx1, ubx1 = ocp.shift_prepare_fn(w_new, r, r_next, *ocp.param_args)  # a parametric OCP's p
    v0 = w_new[coords.NX : coords.NX + 2]
    ok = ca.MX(1)  # qrqp reports failure through its stats only; a non-finite plan is checked by the caller
    return ca.Function(STEP_NAME, [A, g, b, lbx, ubx, w, x0, r, r_next], [v0, w_s, A1, g1, b1, lbx1, ubx1, ok],
                       ["A", "g", "b", "lbx", "ubx", "w", "x0", "r", "r_next"],
                       ["v0", "w_next", "A_next", "g_next", "b_next", "lbx_next", "ubx_next", "ok"])


def build(ocp: Any, folder: str | Path, *, qp_solver: str = "qrqp", cc: str | None = None,
          cflags: tuple[str, ...] = ("-O3",)) -> Path:
    """Generate the step as C in ``folder`` (``uavrig_nmpc_step.c`` and its header) and compile it.

    ``ocp`` must be built with ``compile=False`` (its functions as CasADi graphs: the generated code
    then holds all of them; a compiled OCP's functions are calls into its cached library). Returns the
    shared library's path. Raises RuntimeError with the compiler's message when it fails.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fn = step_function(ocp, qp_solver)
    cg = ca.CodeGenerator(f"{STEP_NAME}.c", {"with_header": True})
    cg.add(fn)
    cg.generate(str(folder) + "/")
    compiler = cc or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler (cc or gcc) to build the generated NMPC step")
    lib = folder / f"lib{STEP_NAME}.so"
    cmd = [compiler, *cflags, "-fPIC", "-shared", str(folder / f"{STEP_NAME}.c"), "-o", str(lib), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"compiling the generated NMPC step failed: {res.stderr.strip()[-2000:]}")
    return lib


class GeneratedRTI:
    """The compiled step, run through ``casadi.external`` (the generated C, no CasADi graph evaluation).

    Args:
        ocp: The OCP the step was generated from (for the initial guess and its first preparation).
        library: The shared library from :func:`build`.

    """

    def __init__(self, ocp: Any, library: str | Path) -> None:
        self.ocp = ocp
        self.fn = ca.external(STEP_NAME, str(library))
        self.reset()

    def reset(self) -> None:
        """Forget the plan: the next step starts from the initial guess at its state."""
        self._w = None
        self._data = None

    def step(self, x0: np.ndarray, r: np.ndarray, r_next: np.ndarray) -> np.ndarray:
        """The input u = [T, M] (2,) for state x0 (8,) and the reference vectors of this and the next sample."""
        ocp = self.ocp
        if self._w is None:
            self._w = ca.DM(ocp.initial_guess(np.asarray(x0, float)))
            self._data = ocp.prepare(self._w, r)
        out = self.fn(*self._data, self._w, x0, r, r_next)
        v0, w_next, *data, _ok = out
        v = np.clip(np.asarray(v0.full()).ravel(), ocp.v_lo, ocp.v_hi)
        self._w, self._data = w_next, tuple(data)
        return ocp.G @ v
