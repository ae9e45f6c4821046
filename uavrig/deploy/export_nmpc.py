"""``uavrig export-c --ctrl nmpc``: the NMPC's real-time iteration as a C library on HPIPM.

The library runs, per sample, what the Python NMPC's direct path runs (:mod:`uavrig.nmpc.direct`):
the same CasADi functions (the fused ``rti_in`` / ``rti_out`` of :class:`uavrig.nmpc.rti.FusedRTI`,
the OCP's ``prep`` and ``shift_prep`` and the EKF's ``predict`` for a run's first sample, and with the
model's additions of :mod:`uavrig.nmpc.augment` the EKF's ``x0``, the QP's first state), generated
as C by CasADi here, and the same QP through HPIPM's C API. What is fixed C is
``c_nmpc/uavrig_nmpc.c`` (the sample's sequence, HPIPM's set-up); what changes from design to design
is written here:

``uavrig_nmpc_fns.c`` / ``.h``
    CasADi's generated code of the functions (their unused arguments marked so that the build is
    clean at ``-Wall -Wextra``);
``uavrig_nmpc_data.h``
    the sizes, the constants (the weights HPIPM takes, with the additions its cross block S, the gap
    Jacobian's block map, the EKF's initial state and covariance, the hover input, the rig parameter
    vector of a parametric build, the HPIPM options, which additions are in)
    and, for each generated function, the call that binds its arguments to the library's buffers by
    their names (an argument the exporter has no buffer for is an :class:`ExportError`, so a new
    input of the functions is seen here and not silently mis-bound);
``Makefile``
    with the casadi wheel's HPIPM and BLASFEO headers and libraries written in;
``nmpc.json``
    what the export was made from, the buffer sizes and the operation counts of the generated code.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import re
import tempfile
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from uavrig.deploy.export_c import ExportError

#: The fixed sources copied into the library folder (the Makefile from its template); the HIL client
#: is the linear library's (``deploy/c/hil_client.c``), with this library behind its hil_controller.h.
SOURCES: tuple[str, ...] = ("uavrig_nmpc.h", "uavrig_nmpc.c", "main.c", "hil_controller.h")
SHARED_SOURCES: tuple[str, ...] = ("hil_client.c", "sample_line.h")
GENERATED = "uavrig_nmpc_fns"
DATA_HEADER = "uavrig_nmpc_data.h"
INFO_JSON = "nmpc.json"
_SIGNATURE = "(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {"

#: The C buffer each generated function's argument is bound to, by the argument's name. ``W_``,
#: ``R_``, ``RN_``, ``WN_``, ``OK_`` are the call macro's parameters (the plan, this and the next
#: sample's reference vector, the shifted plan's buffer, the flag).
_BINDINGS: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "rti_in": ({"x": "(c)->x_pred", "P": "(c)->P_pred", "y": "(c)->y", "lbx": "(c)->lbx", "ubx": "(c)->ubx",
                "w": "(W_)", "p": "UAVRIG_NMPC_PVEC"},
               {"x_u": "(c)->x_upd", "P_u": "(c)->P_upd", "x_0": "(c)->x_0", "lbx_0": "(c)->lb0", "ubx_0": "(c)->ub0"}),
    "rti_out": ({"w": "(W_)", "dx": "(c)->dw", "ok": "&(c)->ok[(OK_)]", "x": "(c)->x_upd", "P": "(c)->P_upd",
                 "r": "(R_)", "r_next": "(RN_)", "p": "UAVRIG_NMPC_PVEC"},
                {"u": "(c)->u_gen", "x_p": "(c)->x_pred", "P_p": "(c)->P_pred", "cost": "&(c)->cost_gen",
                 "w_s": "(WN_)", "A": "(c)->A", "g": "(c)->g", "b": "(c)->b", "lbx": "(c)->lbx", "ubx": "(c)->ubx"}),
    "prep": ({"w": "(W_)", "r": "(R_)", "p": "UAVRIG_NMPC_PVEC", "d": "(c)->d"},
             {"A": "(c)->A", "g": "(c)->g", "b": "(c)->b", "lbx": "(c)->lbx", "ubx": "(c)->ubx"}),
    "shift_prep": ({"w": "(W_)", "r_now": "(R_)", "r": "(RN_)", "p": "UAVRIG_NMPC_PVEC", "d": "(c)->d"},
                   {"cost": "&(c)->cost_gen", "w_s": "(WN_)", "A": "(c)->A", "g": "(c)->g", "b": "(c)->b",
                    "lbx": "(c)->lbx", "ubx": "(c)->ubx"}),
    "predict": ({"x": "(c)->x_upd", "P": "(c)->P_upd", "u": "(c)->u_motors", "p": "UAVRIG_NMPC_PVEC"},
                {"x_p": "(c)->x_pred", "P_p": "(c)->P_pred"}),
    "x0": ({"x": "(c)->x_upd", "p": "UAVRIG_NMPC_PVEC"}, {"x_0": "(c)->x_0"}),
}
_MACRO_ARGS = {"rti_in": "c, W_", "rti_out": "c, W_, OK_, R_, RN_, WN_", "prep": "c, W_, R_",
               "shift_prep": "c, W_, R_, RN_, WN_", "predict": "c", "x0": "c"}


def _lit(v: float) -> str:
    v = float(v)
    if not np.isfinite(v):
        raise ExportError(f"non-finite value {v} in the NMPC's data")
    return repr(v)


def _array(ctype: str, name: str, values: Any) -> str:
    a = np.asarray(values).ravel()
    body = ", ".join(str(int(v)) for v in a) if ctype == "int" else ", ".join(_lit(v) for v in a)
    return f"static const {ctype} {name}[{max(a.size, 1)}] = {{{body or '0'}}};"


def nmpc_functions(ctrl: Any) -> dict[str, ca.Function]:
    """The functions the library runs, by role, as CasADi graphs (the ones the Python NMPC compiles)."""
    from uavrig.nmpc.rti import FusedRTI

    if ctrl.estimator != "ekf":
        raise ExportError(f"estimator '{ctrl.estimator}' cannot run on a board (it needs the true state): "
                          "export with estimator=ekf")
    fused = FusedRTI(ctrl.ocp, ctrl.ekf, compile=False)
    _lin, prep, shift_prep, _fix = ctrl.ocp.graphs
    _update, predict, *extra = ctrl.ekf.graphs
    fns = {"rti_in": fused.rti_in, "rti_out": fused.rti_out, "prep": prep, "shift_prep": shift_prep,
           "predict": predict}
    if extra:  # the model's additions: the OCP's first state from the estimate, for a run's first sample
        x0 = extra[0]
        args = x0.mx_in()
        fns["x0"] = ca.Function("uavrig_nmpc_x0", args, x0.call(args), ["x", *["p"] * (len(args) - 1)], ["x_0"])
    return fns


def _call(role: str, fn: ca.Function) -> str:
    """The macro that binds ``fn``'s arguments to the library's buffers by name and calls it."""
    ins, outs = _BINDINGS[role]
    parts = []
    for i, name in enumerate(fn.name_in()):
        if name not in ins:
            raise ExportError(f"{fn.name()} has an input '{name}' the C library has no buffer for")
        parts.append(f"(c)->arg[{i}] = {ins[name]};")
    for i, name in enumerate(fn.name_out()):
        if name not in outs:
            raise ExportError(f"{fn.name()} has an output '{name}' the C library has no buffer for")
        parts.append(f"(c)->res[{i}] = {outs[name]};")
    parts.append(f"{fn.name()}((c)->arg, (c)->res, (c)->iwork, (c)->work, 0);")
    return f"#define UAVRIG_NMPC_CALL_{role.upper()}({_MACRO_ARGS[role]}) do {{ {' '.join(parts)} }} while (0)"


def generated_source(fns: dict[str, ca.Function]) -> tuple[str, str]:
    """CasADi's C for the functions (source, header), unused arguments marked ``(void)``."""
    with tempfile.TemporaryDirectory(prefix="uavrig-nmpc-c-") as tmp:
        cg = ca.CodeGenerator(f"{GENERATED}.c", {"with_header": True, "verbose": False})
        for fn in fns.values():
            cg.add(fn)
        cg.generate(tmp + "/")
        src = (Path(tmp) / f"{GENERATED}.c").read_text()
        header = (Path(tmp) / f"{GENERATED}.h").read_text()
    src = src.replace(_SIGNATURE, _SIGNATURE + "\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;")
    src = re.sub(r"(_release\(int mem\) \{)", r"\1\n  (void)mem;", src)
    return src, header


#: CasADi's operation codes that are no floating-point operation.
_NOT_FLOPS = frozenset({ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER})


def operation_count(fn: ca.Function) -> dict[str, int]:
    """The floating-point operations of one call of ``fn``, by kind, counted on its expanded graph.

    Each elementary operation (+, -, *, /, sqrt, sin, cos, min, max, a comparison, ...) counts one;
    CasADi's code evaluates the same graph (a mapped function's body once per stage).
    """
    e = fn.expand() if fn.is_a("MXFunction") else fn
    names = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
    count = collections.Counter(names.get(e.instruction_id(k), "other") for k in range(e.n_instructions())
                                if e.instruction_id(k) not in _NOT_FLOPS)
    return dict(sorted(count.items(), key=lambda kv: -kv[1]))


def hpipm_flops_per_iteration(N: int, nx: int, nu: int) -> int:
    """An estimate of HPIPM's floating-point operations per interior-point iteration on this OCP QP.

    The Riccati recursion's dense blocks per stage, with n = nx + nu: the product of [B A]' with the
    cost-to-go's Cholesky factor (2 n nx^2 / 2, triangular), its symmetric rank-nx update (n^2 nx),
    the n x n Cholesky factor (n^3 / 3), and per right-hand side (the predictor and the corrector)
    the two triangular solves and the products (about 4 n^2 + 4 n nx); plus the box constraints'
    vector work (about 40 n per stage: residuals, step length, the barrier update).
    """
    n = nx + nu
    factor = n * nx * nx + n * n * nx + n**3 // 3
    solves = 2 * (4 * n * n + 4 * n * nx)
    return (N + 1) * (factor + solves + 40 * n)


def write_nmpc_library(
    ctrl: Any, out: str | Path, *, preset: str | None = None, source: str = ""
) -> list[Path]:
    """Write the C library of the NMPC controller ``ctrl`` into the folder ``out``; returns the files written.

    ``preset`` is the preset it was built from and ``source`` names what it was designed for (the
    scenario or the parameters), for the header's comment and ``nmpc.json``. Written through
    :func:`uavrig.files.atomic_folder`: an interrupted export leaves no half-written library under ``out``.
    """
    from uavrig.coords import NY
    from uavrig.files import atomic_folder
    from uavrig.nmpc.direct import HPIPM_MODES, a_map, option_arrays
    from uavrig.nmpc.ocp import NV, NX, param_vector

    ocp, ekf = ctrl.ocp, ctrl.ekf
    fns = nmpc_functions(ctrl)
    try:
        mode, opt_values, opt_set = option_arrays(dict(ctrl.config.qp_options))
    except ValueError as exc:
        raise ExportError(str(exc)) from None
    src, header = generated_source(fns)
    from uavrig.nmpc.direct import HPIPM_INT_OPTIONS, HPIPM_REAL_OPTIONS

    setters = [f"(arg).{k} = {_lit(v) if k in HPIPM_REAL_OPTIONS else int(v)};"
               for k, v, given in zip((*HPIPM_REAL_OPTIONS, *HPIPM_INT_OPTIONS), opt_values, opt_set, strict=True)
               if given]
    p = param_vector(ocp.params) if ocp.parametric else np.zeros(0)
    sizes = {a: max(1, max(int(getattr(f, f"sz_{a}")()) for f in fns.values())) for a in ("arg", "res", "iw", "w")}
    nx_e, ny = fns["rti_in"].nnz_in(0), fns["rti_in"].nnz_in(2)
    N, nxq, aug = ocp.N, ocp.nx, ocp.aug
    S = getattr(ocp, "cross_weight", None)  # the motor-rate penalty's cross block, with the additions
    has_s = S is not None and bool(np.any(S))
    d_index = NX + aug.na if aug is not None else 0
    s = ctrl.ocp_settings
    lines = [
        "/* Generated by `uavrig export-c --ctrl nmpc`: the sizes and numbers of one NMPC. Do not edit; export",
        "   again. */",
        f"/* {source or 'Table 1 parameters'}; preset {preset or '-'}; N = {N}, input set {s.input_set}, "
        f"Ts = {ctrl.design.Ts} s */",
        "#ifndef UAVRIG_NMPC_DATA_H",
        "#define UAVRIG_NMPC_DATA_H",
        "",
        f"#define UAVRIG_NMPC_N {N}  /* horizon */",
        f"#define UAVRIG_NMPC_NX {nx_e}  /* the EKF's state */",
        f"#define UAVRIG_NMPC_NY {ny}  /* measured outputs */",
        f"#define UAVRIG_NMPC_NXQ {nxq}  /* the QP's state per stage */",
        f"#define UAVRIG_NMPC_NV {NV}  /* the QP's input per stage */",
        f"#define UAVRIG_NMPC_NW {ocp.nw}  /* the QP's variables */",
        f"#define UAVRIG_NMPC_NR {2 * (N + 1)}  /* the reference vector */",
        f"#define UAVRIG_NMPC_NB {N * nxq}  /* the gap constraints */",
        f"#define UAVRIG_NMPC_AUGMENTED {int(aug is not None)}  /* the model's additions (latency, offset-free, "
        "rate penalty) */",
        f"#define UAVRIG_NMPC_HAS_D {int(aug is not None and aug.nd > 0)}  /* input disturbances in the EKF */",
        f"#define UAVRIG_NMPC_D_INDEX {d_index}  /* where they are in the EKF's state */",
        f"#define UAVRIG_NMPC_HAS_S {int(has_s)}  /* HPIPM's cross block S (the motor-rate penalty) */",
        f"#define UAVRIG_NMPC_NNZ_A {fns['rti_out'].nnz_out(fns['rti_out'].index_out('A'))}  /* the gap Jacobian's */",
        *(f"#define UAVRIG_NMPC_SZ_{a.upper()} {v}" for a, v in sizes.items()),
        f"#define UAVRIG_NMPC_TS {_lit(ctrl.design.Ts)}",
        f"#define UAVRIG_NMPC_A1 {_lit(ocp.params.a1)}",
        f"#define UAVRIG_NMPC_THRUST_MAX {_lit(ocp.params.thrust_max)}",
        f"#define UAVRIG_NMPC_BUDGET_S {_lit(ctrl.budget_s)}",
        f"#define UAVRIG_NMPC_SQP_ITERATIONS {ctrl.sqp_iterations}",
        f"#define UAVRIG_NMPC_SQP_TOL {_lit(ctrl.sqp_tol)}",
        f"#define UAVRIG_NMPC_HPIPM_MODE {mode}  /* {', '.join(f'{v} {k}' for k, v in HPIPM_MODES.items())} */",
        f"#define UAVRIG_NMPC_HPIPM_OPTIONS(arg) do {{ {' '.join(setters)} }} while (0)",
        "",
        _array("int", "UAVRIG_NMPC_A_MAP", a_map(ocp)),
        _array("double", "UAVRIG_NMPC_QDIAG", ocp.stage_state_weights),
        _array("double", "UAVRIG_NMPC_RMAT", np.asarray(ocp.input_weight).T),
        _array("double", "UAVRIG_NMPC_P0", np.diag(ekf.initial_covariance())),
        _array("double", "UAVRIG_NMPC_X_INIT", ekf.initial_state(np.zeros(NY))),
        _array("double", "UAVRIG_NMPC_SMAT", np.asarray(S, float).T if has_s else [0.0]),
        _array("double", "UAVRIG_NMPC_V_HOVER", ocp.v_from_u(np.array(ocp.params.u_hover))),
        _array("double", "UAVRIG_NMPC_G", ocp.G),
        _array("double", "UAVRIG_NMPC_V_LO", ocp.v_lo),
        _array("double", "UAVRIG_NMPC_V_HI", ocp.v_hi),
        _array("double", "UAVRIG_NMPC_PVEC", p if p.size else [0.0]),
        "",
        *(_call(role, fn) for role, fn in fns.items()),
        "",
        "#endif",
        "",
    ]
    import casadi

    cdir = Path(casadi.__file__).parent
    makefile = (resources.files("uavrig.deploy") / "c_nmpc" / "Makefile.in").read_text()
    makefile = makefile.replace("@HPIPM_INC@", str(cdir / "include")).replace("@HPIPM_LIB@", str(cdir))
    flops = {role: operation_count(fn) for role, fn in fns.items()}
    info = {
        "controller": "nmpc", "preset": preset, "source": source, "settings": dict(ctrl.settings),
        "Ts": ctrl.design.Ts, "N": N, "nw": ocp.nw, "parametric": bool(ocp.parametric),
        "hpipm": {"mode": mode, **{k: float(v) for k, v, g in zip((*HPIPM_REAL_OPTIONS, *HPIPM_INT_OPTIONS),
                                                                   opt_values, opt_set, strict=True) if g}},
        "operations": {role: {"total": sum(c.values()), **c} for role, c in flops.items()},
        "hpipm_flops_per_iteration": hpipm_flops_per_iteration(N, nxq, NV),
        "additions": None if aug is None else {
            "latency": dataclasses.asdict(aug.latency), "offset_free": bool(ctrl.config.offset_free),
            "rate_weight": [float(v) for v in ctrl.config.rate_weight], "ocp_states": nxq, "ekf_states": nx_e},
    }
    out = Path(out)
    src_dir = resources.files("uavrig.deploy") / "c_nmpc"
    with atomic_folder(out) as tmp:
        for name in SOURCES:
            (tmp / name).write_bytes((src_dir / name).read_bytes())
        for name in SHARED_SOURCES:
            (tmp / name).write_bytes((resources.files("uavrig.deploy") / "c" / name).read_bytes())
        (tmp / "Makefile").write_text(makefile)
        (tmp / f"{GENERATED}.c").write_text(src)
        (tmp / f"{GENERATED}.h").write_text(header)
        (tmp / DATA_HEADER).write_text("\n".join(lines))
        (tmp / INFO_JSON).write_text(json.dumps(info, indent=1, default=str))
    written = (*SOURCES, *SHARED_SOURCES, "Makefile", f"{GENERATED}.c", f"{GENERATED}.h", DATA_HEADER, INFO_JSON)
    return [out / n for n in written]
