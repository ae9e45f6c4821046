"""The real-time iteration's sample without CasADi's Python layer: compiled code and HPIPM through ctypes.

:class:`DirectRTI` runs the same three pieces as :class:`uavrig.nmpc.rti.FusedRTI` with the QP
between them: ``rti_in`` (EKF update, or the true state, x_0 into the step bounds), the QP (and, for
SQP iterations after the first, ``rti_prep`` at the moved plan and another QP), ``rti_out`` (the
input, the EKF prediction, the next preparation). Here the two compiled functions are called through their
generated C API (``name(arg, res, iw, w, mem)``, from the same cached library) on preallocated
numpy buffers, and the QP through HPIPM's own C API (the ``libhpipm`` and ``libblasfeo`` of the
casadi wheel, with its headers) by a small C shim whose HPIPM structures and workspace are created
once. CasADi's ``conic`` interface creates HPIPM's dimension, QP, solution, argument and workspace
structures on every call and needs its data as CasADi matrices (every numpy conversion of these
vectors costs time): measured side by side on the same QPs, the shim's call is the faster, with the
same step bit for bit (benchmarks/nmpc_hpipm_direct.py; the figures in docs/nmpc.md).

The QP is the interface's: HPIPM's stage-wise OCP QP with x_{k+1} = A_k x_k + B_k v_k + b_k (A_k,
B_k the stage Jacobian's blocks, b_k minus the gap), Q, R the weights (H / 2, the gradient g / 2,
as CasADi passes them), every state and input bounded, x_0 fixed by equal bounds, HPIPM's options
from the mode's defaults and then each option given (:data:`HPIPM_OPTIONS`, over
:data:`uavrig.nmpc.ocp.HPIPM_DEFAULTS`) set as CasADi's interface sets it, a field of HPIPM's
argument structure; with ``warm_start`` the guess is zero, as the interface's without an x0.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import subprocess
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from uavrig.nmpc import cache
from uavrig.nmpc.ocp import HPIPM_DEFAULTS, NV, NX, OCP
from uavrig.nmpc.rti import FusedRTI

#: HPIPM's ``enum hpipm_mode``.
HPIPM_MODES: dict[str, int] = {"speed_abs": 0, "speed": 1, "balance": 2, "robust": 3}

#: The HPIPM options CasADi's ``hpipm`` interface accepts besides ``mode`` (fields of HPIPM's
#: ``d_ocp_qp_ipm_arg``, set after the mode's defaults), in the shim's order: the real ones, then
#: the integer ones. The direct path takes every one of them.
HPIPM_REAL_OPTIONS: tuple[str, ...] = ("mu0", "alpha_min", "res_g_max", "res_b_max", "res_d_max", "res_m_max",
                                       "reg_prim", "lam_min", "t_min")
HPIPM_INT_OPTIONS: tuple[str, ...] = ("iter_max", "stat_max", "pred_corr", "cond_pred_corr", "itref_pred_max",
                                      "itref_corr_max", "lq_fact", "warm_start", "abs_form", "comp_dual_sol_eq",
                                      "comp_res_exit")
HPIPM_OPTIONS: tuple[str, ...] = ("mode", *HPIPM_REAL_OPTIONS, *HPIPM_INT_OPTIONS)


def option_arrays(hpipm_options: dict[str, Any]) -> tuple[int, np.ndarray, np.ndarray]:
    """(mode number, option values, which are set) for the shim; ValueError naming an unknown option."""
    extra = set(hpipm_options) - set(HPIPM_OPTIONS)
    if extra:
        raise ValueError(f"unknown HPIPM option(s) {sorted(extra)}; known: {', '.join(HPIPM_OPTIONS)}")
    opts = {**HPIPM_DEFAULTS, **hpipm_options}
    names = (*HPIPM_REAL_OPTIONS, *HPIPM_INT_OPTIONS)
    values = np.array([float(opts.get(k, 0)) for k in names])
    given = np.array([int(k in opts) for k in names], dtype=np.int32)
    return HPIPM_MODES[str(opts["mode"])], values, given

#: The C shim's source (hpipm_shim.c beside this module), compiled once per machine and source.
SHIM = (Path(__file__).resolve().parent / "hpipm_shim.c").read_text()


def shim_library() -> Path | None:
    """The compiled shim (cached like the generated code, keyed by its source, the compiler, its
    flags and the casadi wheel's HPIPM), or None without a compiler or when it does not build.
    """
    compiler = cache.find_compiler()
    if compiler is None:
        return None
    cdir = Path(ca.__file__).parent
    flags = (*cache.build_flags(compiler), f"-I{cdir / 'include'}")
    libs = (f"-L{cdir}", "-lhpipm", "-lblasfeo", f"-Wl,-rpath,{cdir}")
    h = hashlib.sha256()
    for part in (SHIM, ca.__version__, str(cdir), compiler, " ".join(flags), " ".join(libs), cache.cpu_identity()):
        h.update(part.encode())
        h.update(b"\0")
    try:
        lib = cache.cache_dir() / f"uavrig_hpipm_shim_{h.hexdigest()[:16]}.so"
        if not lib.exists():
            cache.build(SHIM, "uavrig_hpipm_shim", lib, compiler, flags, libs)
    except (OSError, subprocess.CalledProcessError):
        return None
    return lib


def load_shim(path: str | Path) -> ctypes.CDLL:
    """The compiled shim at ``path`` (:func:`shim_library`), loaded with its two functions' C signatures."""
    dll = ctypes.CDLL(str(path))
    dll.uavrig_hpipm_create.restype = ctypes.c_void_p
    dll.uavrig_hpipm_create.argtypes = [ctypes.c_int] * 4 + [ctypes.c_void_p] * 3 + [ctypes.c_int] + [
        ctypes.c_void_p] * 2
    dll.uavrig_hpipm_solve.restype = ctypes.c_int
    dll.uavrig_hpipm_solve.argtypes = [ctypes.c_void_p] * 8
    return dll


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


class _CFunction:
    """One CasADi-generated C function of a library, called on numpy buffers (bound once per set)."""

    def __init__(
        self, dll: ctypes.CDLL, fn: ca.Function, bindings: list[tuple[list[np.ndarray], list[np.ndarray]]]
    ) -> None:
        name = fn.name()
        sz = [ctypes.c_longlong() for _ in range(4)]
        getattr(dll, f"{name}_work")(*[ctypes.byref(v) for v in sz])
        n_arg, n_res = max(int(sz[0].value), fn.n_in()), max(int(sz[1].value), fn.n_out())
        self._iw = np.zeros(max(int(sz[2].value), 1), dtype=np.int64)
        self._w = np.zeros(max(int(sz[3].value), 1))
        self._fn = getattr(dll, name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
        self._dll, self._name = dll, name
        if hasattr(dll, name + "_incref"):
            getattr(dll, name + "_incref")()
        checkout = getattr(dll, f"{name}_checkout", None)
        self._mem = int(checkout()) if checkout is not None else 0
        self._sets = []
        for inputs, outputs in bindings:
            for i, a in enumerate(inputs):
                if a.size != fn.nnz_in(i):
                    raise ValueError(f"{name}: input {i} has {a.size} entries, expected {fn.nnz_in(i)}")
            for i, a in enumerate(outputs):
                if a.size != fn.nnz_out(i):
                    raise ValueError(f"{name}: output {i} has {a.size} entries, expected {fn.nnz_out(i)}")
            arg = (ctypes.c_void_p * n_arg)(*[_ptr(a) for a in inputs])
            res = (ctypes.c_void_p * n_res)(*[_ptr(a) for a in outputs])
            self._sets.append((arg, res))
        self._iw_p, self._w_p = _ptr(self._iw), _ptr(self._w)
        self._keep = bindings  # the buffers live as long as the pointers

    def release(self) -> None:
        """Give the function's memory back (its ``_release`` and ``_decref``); once."""
        dll, name, self._dll = self._dll, self._name, None
        if dll is None:
            return
        release = getattr(dll, f"{name}_release", None)
        if release is not None:
            release.argtypes = [ctypes.c_int]
            release(self._mem)
        if hasattr(dll, name + "_decref"):
            getattr(dll, name + "_decref")()

    def __call__(self, which: int = 0) -> None:
        arg, res = self._sets[which]
        if self._fn(arg, res, self._iw_p, self._w_p, self._mem):
            raise RuntimeError(f"{self._fn.__name__} returned an error")


class DirectRTI:
    """The sample of :class:`~uavrig.nmpc.rti.FusedRTI` on numpy buffers with HPIPM's C API (module doc).

    Args:
        fused: The compiled fused functions (``fused.library`` must be set); with the EKF or for the
            true state (``fused.ekf`` None), with ``rti_prep`` for SQP iterations after the first.
        shim: The compiled shim library (:func:`shim_library`).
        hpipm_options: The HPIPM options (any of :data:`HPIPM_OPTIONS`, over :data:`HPIPM_DEFAULTS`).

    The state (estimate, covariance, plan, prepared QP data, reference vectors) lives in the buffers
    while it runs: :meth:`load` puts it there from CasADi matrices, :meth:`export` gives it back.
    """

    def __init__(self, fused: FusedRTI, shim: Path, hpipm_options: dict[str, Any]) -> None:
        if fused.library is None:
            raise ValueError("DirectRTI needs the compiled fused functions")
        mode, opt_values, opt_set = option_arrays(hpipm_options)
        ocp: OCP = fused.ocp
        self.ocp, self.fused = ocp, fused
        self.truth = fused.ekf is None
        N, nw, nr = ocp.N, ocp.nw, 2 * (ocp.N + 1)
        nnz = ocp.a_sparsity.nnz()
        z = np.zeros
        nxe = NX if fused.ekf is None else fused.ekf.nx  # 8, or the augmented filter's state (uavrig.nmpc.augment)
        self.nxe = nxe
        self.x_pred, self.P_pred = z(nxe), z(nxe * nxe)  # the EKF's state between samples
        self.x_upd, self.P_upd = z(nxe), z(nxe * nxe)  # the estimate (or the true state) of this sample
        #: With the model's additions: the OCP's first state (nx), predicted through the commands in flight.
        self.x_0 = z(ocp.nx)
        #: With the model's additions: the disturbance estimate (2,) ``rti_prep`` takes (zeros unless offset-free).
        self.d = z(2)
        self.y = z(4)
        self.lbx, self.ubx, self.lb0, self.ub0 = z(nw), z(nw), z(nw), z(nw)
        self.A, self.g, self.b = z(nnz), z(nw), z(N * ocp.nx)
        self.W = [z(nw), z(nw)]  # the plan, double-buffered (rti_out reads one, writes the other)
        self.w_sqp = z(nw)  # SQP iterations: the plan after all steps but the last
        self.R = [z(nr), z(nr)]  # this sample's and the next sample's reference vectors
        self.dw = z(nw)
        self.ok = [z(1), np.ones(1)]
        self.u, self.cost = z(2), z(1)
        self.p = np.asarray(ocp.param_args[0].nonzeros(), float) if ocp.param_args else None
        self.cur = 0
        self._base = 0  # 0: the step is from W[cur]; 1: from w_sqp (after an SQP iteration)
        dll = ctypes.CDLL(str(fused.library))
        fns = fused.functions
        self._in = _CFunction(dll, fns["rti_in"], [self._bind(fns["rti_in"], c) for c in (0, 1)])
        out_sets = [self._bind(fns["rti_out"], c, base, ok) for base in (0, 1) for c in (0, 1) for ok in (0, 1)]
        self._out = _CFunction(dll, fns["rti_out"], out_sets)
        self._prep = (_CFunction(dll, fns["rti_prep"], [self._bind(fns["rti_prep"], c) for c in (0, 1)])
                      if "rti_prep" in fns else None)
        sdll = load_shim(shim)
        self._amap = a_map(ocp)
        self._qd = np.ascontiguousarray(np.asarray(ocp.stage_state_weights, float).ravel())
        self._rm = np.ascontiguousarray(np.asarray(ocp.input_weight, float).T.ravel())
        self._opt, self._opt_set, self._mode = opt_values, opt_set, mode
        self._handle = sdll.uavrig_hpipm_create(N, ocp.nx, NV, len(self._amap), _ptr(self._amap), _ptr(self._qd),
                                                _ptr(self._rm), mode, _ptr(self._opt), _ptr(self._opt_set))
        if not self._handle:
            raise MemoryError("HPIPM's workspace could not be allocated")
        S = getattr(ocp, "cross_weight", None)  # the motor-rate penalty's cross block (uavrig.nmpc.augment)
        if S is not None and np.any(S):
            self._s_blk = np.ascontiguousarray(np.asarray(S, float).T.ravel())  # column-major nu x nx
            sdll.uavrig_hpipm_set_S.restype = None
            sdll.uavrig_hpipm_set_S.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            sdll.uavrig_hpipm_set_S(self._handle, _ptr(self._s_blk))
        sdll.uavrig_hpipm_free.restype = None
        sdll.uavrig_hpipm_free.argtypes = [ctypes.c_void_p]
        self._free = sdll.uavrig_hpipm_free
        self._iter = ctypes.c_int(0)
        self._solve = sdll.uavrig_hpipm_solve
        self._solve_args = (self._handle, _ptr(self.A), _ptr(self.g), _ptr(self.b), _ptr(self.lb0), _ptr(self.ub0),
                            _ptr(self.dw), ctypes.addressof(self._iter))
        self._keep = (dll, sdll)

    def buffers(self, c: int, base: int = 0, ok: int = 0) -> dict[str, np.ndarray]:
        """The buffers of the fused functions' inputs and outputs by name, for plan buffer c.

        ``base`` 1 makes the step's starting plan ``w_sqp``; ``ok`` picks the flag's buffer.
        """
        w = self.w_sqp if base else self.W[c]
        named = {
            "in": {"x": self.x_upd if self.truth else self.x_pred, "P": self.P_pred, "y": self.y, "lbx": self.lbx,
                   "ubx": self.ubx, "w": self.W[c]},
            "in_out": {"x_u": self.x_upd, "P_u": self.P_upd, "x_0": self.x_0, "lbx_0": self.lb0, "ubx_0": self.ub0},
            "out": {"w": w, "dx": self.dw, "ok": self.ok[ok], "x": self.x_upd, "P": self.P_upd, "r": self.R[c],
                    "r_next": self.R[1 - c]},
            "out_out": {"u": self.u, "x_p": self.x_pred, "P_p": self.P_pred, "cost": self.cost, "w_s": self.W[1 - c],
                        "A": self.A, "g": self.g, "b": self.b, "lbx": self.lbx, "ubx": self.ubx},
            "prep": {"w": self.w_sqp, "r": self.R[c], "d": self.d},
            "prep_out": {"A": self.A, "g": self.g, "b": self.b, "lbx": self.lbx, "ubx": self.ubx},
        }
        if self.p is not None:
            named["out"]["p"] = named["prep"]["p"] = self.p
            if self.fused.in_args:  # rti_in takes p with the model's additions
                named["in"]["p"] = self.p
        return named

    def _bind(self, fn: ca.Function, c: int, base: int = 0, ok: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The buffers for ``fn``'s inputs and outputs, matched by their names."""
        kind = {"rti_in": "in", "rti_out": "out", "rti_prep": "prep"}[
            next(k for k, f in self.fused.functions.items() if f.name() == fn.name())]
        named = self.buffers(c, base, ok)
        ins, outs = named[kind], named[f"{kind}_out"]
        try:
            return [ins[n] for n in fn.name_in()], [outs[n] for n in fn.name_out()]
        except KeyError as exc:
            raise ValueError(f"DirectRTI: {fn.name()} has an argument {exc} it has no buffer for") from None

    # ----- state in and out -----
    def close(self) -> None:
        """Free HPIPM's workspace and the compiled functions' memory (once; the object is unusable after)."""
        handle, self._handle = self._handle, None
        self._solve_args = ()  # a solve after this raises instead of touching freed memory
        if handle:
            self._free(handle)
            for fn in (self._in, self._out, self._prep):
                if fn is not None:
                    fn.release()

    def load(self, x: Any, P: Any, w: Any, r: Any, data: tuple[Any, ...]) -> None:
        """Put the EKF's predicted state, the plan, its reference vector and its prepared QP data in the buffers.

        ``x`` and ``P`` are None for the true state (nothing of the EKF's to keep).
        """
        self.cur = 0
        if x is not None:
            self.x_pred[:] = np.asarray(ca.DM(x).nonzeros())
            self.P_pred[:] = np.asarray(ca.DM(P).nonzeros())
        self.W[0][:] = np.asarray(ca.DM(w).nonzeros())
        self.R[0][:] = np.asarray(ca.DM(r).nonzeros())
        A, g, b, lbx, ubx = data
        for buf, m in ((self.A, A), (self.g, g), (self.b, b), (self.lbx, lbx), (self.ubx, ubx)):
            buf[:] = np.asarray(m.nonzeros())

    def export(self) -> tuple[ca.DM, ca.DM, ca.DM, ca.DM, tuple[ca.DM, ...]]:
        """(x, P, plan, reference vector, QP data) as CasADi matrices, as :meth:`load` takes them."""
        c = self.cur
        A = ca.DM(self.ocp.a_sparsity, self.A.tolist())
        data = (A, ca.DM(self.g), ca.DM(self.b), ca.DM(self.lbx), ca.DM(self.ubx))
        nxe = self.nxe
        return (ca.DM(self.x_pred), ca.DM(self.P_pred.reshape(nxe, nxe, order="F")), ca.DM(self.W[c]), ca.DM(self.R[c]),
                data)

    @property
    def plan(self) -> np.ndarray:
        """The current (shifted) plan w (nw,)."""
        return self.W[self.cur].copy()

    # ----- the sample -----
    def update(self, y: np.ndarray) -> np.ndarray:
        """EKF update with y (4,) and x_0 into the step bounds; returns the estimate x_k|k (8,) (a copy)."""
        self.y[:] = y
        self._in(self.cur)
        return self.x_upd[:NX].copy()

    def set_state(self, x: np.ndarray) -> np.ndarray:
        """(The true state) x (8,) into the step bounds' x_0 block; returns it (a copy)."""
        self.x_upd[:] = x
        self._in(self.cur)
        return self.x_upd.copy()

    def solve_qp(self) -> tuple[int, int]:
        """The QP (HPIPM, C API): (HPIPM's status, its iterations); the step is in :attr:`dw`."""
        status = self._solve(*self._solve_args)
        return int(status), int(self._iter.value)

    def qp_snapshot(self) -> dict[str, Any]:
        """The QP the shim solves next (or solved last) in its own layout, copied: for studies of the QP alone.

        Keys: ``N``, ``nx``, ``nu``, ``A`` (the gap Jacobian's nonzeros), ``a_map`` (:func:`a_map`), ``g``,
        ``b``, ``lbx``, ``ubx`` (the step bounds, x_0's block fixed), ``Qd`` (the stage state weights),
        ``Rm`` (the input weight, column-major), ``S`` (the cross block, column-major nu x nx, or None),
        ``mode``, ``options``, ``options_set`` (:func:`option_arrays`), ``dw`` (the last step).
        """
        s_blk = getattr(self, "_s_blk", None)
        return {"N": self.ocp.N, "nx": self.ocp.nx, "nu": NV, "A": self.A.copy(), "a_map": self._amap.copy(),
                "g": self.g.copy(), "b": self.b.copy(), "lbx": self.lb0.copy(), "ubx": self.ub0.copy(),
                "Qd": self._qd.copy(), "Rm": self._rm.copy(), "S": None if s_blk is None else s_blk.copy(),
                "mode": self._mode, "options": self._opt.copy(), "options_set": self._opt_set.copy(),
                "dw": self.dw.copy()}

    def step_is_finite(self) -> bool:
        """Whether every entry of the QP's step is finite."""
        return math.isfinite(float(self.dw @ self.dw))

    def next_iteration(self) -> None:
        """An SQP iteration after a step: the plan moved by it, the QP prepared there with x_0 fixed."""
        if self._prep is None:
            raise RuntimeError("DirectRTI: SQP iterations need the fused functions built with sqp=True")
        c = self.cur
        if self._base:
            self.w_sqp += self.dw
        else:
            np.add(self.W[c], self.dw, out=self.w_sqp)
        self._base = 1
        aug = self.ocp.aug
        if aug is not None and aug.nd:  # the disturbance this sample's QP was prepared with: the prediction's
            i0 = NX + aug.na
            self.d[:] = self.x_pred[i0 : i0 + 2]
        self._prep(c)
        self.lb0[:] = self.lbx  # fix_x0: the x_0 block of the step bounds x_0 - w_0
        self.ub0[:] = self.ubx
        nx = self.ocp.nx
        x0 = self.x_0 if self.fused.augmented else self.x_upd  # the OCP's first state
        np.subtract(x0, self.w_sqp[:nx], out=self.lb0[:nx])
        self.ub0[:nx] = self.lb0[:nx]

    def advance(self, ok: bool, r_next: np.ndarray) -> tuple[np.ndarray, float]:
        """The input and the next preparation (the step applied when ``ok``, else the plan's next input).

        Returns (u = [T, M] (2,), the plan's cost for this sample's reference).
        """
        c = self.cur
        base = self._base if ok else 0  # the fallback is the previous plan, shifted
        self.R[1 - c][:] = r_next
        self._out(4 * base + 2 * c + int(ok))
        self.cur, self._base = 1 - c, 0
        return self.u.copy(), float(self.cost[0])


def a_map(ocp: OCP) -> np.ndarray:
    """For each nonzero of the gap Jacobian (CCS order), its place in the stage blocks A_k, B_k; -1 for -I."""
    nx = ocp.nx
    n = nx + NV
    sp = ocp.a_sparsity
    colind, row = sp.colind(), sp.row()
    out = np.full(sp.nnz(), -1, dtype=np.int32)
    for j in range(sp.size2()):
        kc, within = divmod(j, n)
        for e in range(colind[j], colind[j + 1]):
            k, ii = divmod(row[e], nx)
            if kc == k:
                base = k * nx * n
                out[e] = base + ii + within * nx if within < nx else base + nx * nx + ii + (within - nx) * nx
    return out
