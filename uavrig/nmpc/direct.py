"""The real-time iteration's sample without CasADi's Python layer: compiled code and HPIPM through ctypes.

:class:`DirectRTI` runs the same three pieces as :class:`uavrig.nmpc.rti.FusedRTI` with the QP
between them: ``rti_in`` (EKF update, x_0 into the step bounds), the QP, ``rti_out`` (the input, the
EKF prediction, the next preparation). Here the two compiled functions are called through their
generated C API (``name(arg, res, iw, w, mem)``, from the same cached library) on preallocated
numpy buffers, and the QP through HPIPM's own C API (the ``libhpipm`` and ``libblasfeo`` of the
casadi wheel, with its headers) by a small C shim whose HPIPM structures and workspace are created
once. CasADi's ``conic`` interface creates HPIPM's dimension, QP, solution, argument and workspace
structures on every call and needs its data as CasADi matrices (every numpy conversion of these
vectors costs 10-400 us): measured side by side on the same QPs, the shim's call took 0.55-0.62 of
the interface's, with the same step bit for bit (benchmarks/nmpc_hpipm_direct.py; docs/nmpc.md).

The QP is the interface's: HPIPM's stage-wise OCP QP with x_{k+1} = A_k x_k + B_k v_k + b_k (A_k,
B_k the stage Jacobian's blocks, b_k minus the gap), Q, R the weights (H / 2, the gradient g / 2,
as CasADi passes them), every state and input bounded, x_0 fixed by equal bounds, HPIPM's options
from the mode's defaults and mu0 as :data:`uavrig.nmpc.ocp.HPIPM_DEFAULTS` set them.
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
        fused: The compiled fused functions (``fused.library`` must be set).
        shim: The compiled shim library (:func:`shim_library`).
        hpipm_options: The real-time iteration's HPIPM options; only ``mode`` and ``mu0`` are
            supported here (other options: use the CasADi interface).

    The state (estimate, covariance, plan, prepared QP data, reference vectors) lives in the buffers
    while it runs: :meth:`load` puts it there from CasADi matrices, :meth:`export` gives it back.
    """

    def __init__(self, fused: FusedRTI, shim: Path, hpipm_options: dict[str, Any]) -> None:
        if fused.library is None:
            raise ValueError("DirectRTI needs the compiled fused functions")
        extra = set(hpipm_options) - {"mode", "mu0"}
        if extra:
            raise ValueError(f"DirectRTI supports the HPIPM options mode and mu0 only, not {sorted(extra)}")
        ocp: OCP = fused.ocp
        self.ocp, self.fused = ocp, fused
        N, nw, nr = ocp.N, ocp.nw, 2 * (ocp.N + 1)
        nnz = ocp.a_sparsity.nnz()
        z = np.zeros
        nxe = fused.ekf.nx  # 8, or the augmented filter's state (uavrig.nmpc.augment)
        self.nxe = nxe
        self.x_pred, self.P_pred = z(nxe), z(nxe * nxe)  # the EKF's state between samples
        self.x_upd, self.P_upd = z(nxe), z(nxe * nxe)
        self.y = z(4)
        self.lbx, self.ubx, self.lb0, self.ub0 = z(nw), z(nw), z(nw), z(nw)
        self.A, self.g, self.b = z(nnz), z(nw), z(N * ocp.nx)
        self.W = [z(nw), z(nw)]  # the plan, double-buffered (rti_out reads one, writes the other)
        self.R = [z(nr), z(nr)]  # this sample's and the next sample's reference vectors
        self.dw = z(nw)
        self.ok = [z(1), np.ones(1)]
        self.u, self.cost = z(2), z(1)
        self.p = np.asarray(ocp.param_args[0].nonzeros(), float) if ocp.param_args else None
        self.cur = 0
        dll = ctypes.CDLL(str(fused.library))
        gin, gout = fused.rti_in, fused.rti_out
        pin = [] if self.p is None else [self.p]
        pin_in = pin if fused.in_args else []  # rti_in takes p with the model's additions (parametric)
        in_sets = [([self.x_pred, self.P_pred, self.y, self.lbx, self.ubx, self.W[c], *pin_in],
                    [self.x_upd, self.P_upd, self.lb0, self.ub0]) for c in (0, 1)]
        out_sets = []
        for c in (0, 1):
            for ok in (0, 1):
                inputs = [self.W[c], self.dw, self.ok[ok], self.x_upd, self.P_upd, self.R[c], self.R[1 - c], *pin]
                outputs = [self.u, self.x_pred, self.P_pred, self.cost, self.W[1 - c], self.A, self.g, self.b,
                           self.lbx, self.ubx]
                out_sets.append((inputs, outputs))
        self._in = _CFunction(dll, gin, in_sets)
        self._out = _CFunction(dll, gout, out_sets)
        sdll = ctypes.CDLL(str(shim))
        sdll.uavrig_hpipm_create.restype = ctypes.c_void_p
        sdll.uavrig_hpipm_create.argtypes = [ctypes.c_int] * 4 + [ctypes.c_void_p] * 3 + [ctypes.c_int, ctypes.c_double]
        sdll.uavrig_hpipm_solve.restype = ctypes.c_int
        sdll.uavrig_hpipm_solve.argtypes = [ctypes.c_void_p] * 8
        self._amap = a_map(ocp)
        self._qd = np.ascontiguousarray(np.asarray(ocp.stage_state_weights, float).ravel())
        self._rm = np.ascontiguousarray(np.asarray(ocp.input_weight, float).T.ravel())
        opts = {**HPIPM_DEFAULTS, **hpipm_options}
        self._handle = sdll.uavrig_hpipm_create(N, ocp.nx, NV, len(self._amap), _ptr(self._amap), _ptr(self._qd),
                                                _ptr(self._rm), HPIPM_MODES[str(opts["mode"])], float(opts["mu0"]))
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

    # ----- state in and out -----
    def close(self) -> None:
        """Free HPIPM's workspace and the compiled functions' memory (once; the object is unusable after)."""
        handle, self._handle = self._handle, None
        self._solve_args = ()  # a solve after this raises instead of touching freed memory
        if handle:
            self._free(handle)
            self._in.release()
            self._out.release()

    def load(self, x: Any, P: Any, w: Any, r: Any, data: tuple[Any, ...]) -> None:
        """Put the EKF's predicted state, the plan, its reference vector and its prepared QP data in the buffers."""
        self.cur = 0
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

    def solve_qp(self) -> tuple[int, int]:
        """The QP (HPIPM, C API): (HPIPM's status, its iterations); the step is in :attr:`dw`."""
        status = self._solve(*self._solve_args)
        return int(status), int(self._iter.value)

    def step_is_finite(self) -> bool:
        """Whether every entry of the QP's step is finite."""
        return math.isfinite(float(self.dw @ self.dw))

    def advance(self, ok: bool, r_next: np.ndarray) -> tuple[np.ndarray, float]:
        """The input and the next preparation (the step applied when ``ok``, else the plan's next input).

        Returns (u = [T, M] (2,), the plan's cost for this sample's reference).
        """
        c = self.cur
        self.R[1 - c][:] = r_next
        self._out(2 * c + int(ok))
        self.cur = 1 - c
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
