"""Output-error (simulation-error) fitting of the rig's parameters to one or several experiments.

The fitting model is the analytic model with the experiment's joints locked
(:mod:`uavrig.identify.simulate`), simulated from the data's own inputs. Unknowns: the chosen physical
parameters (shared by all experiments) and, per experiment, the initial positions and velocities of
the free coordinates (and constant output offsets where asked) as nuisance parameters.
``scipy.optimize.least_squares`` minimizes the weighted simulation error with bounds; the covariance
comes from the Jacobian and the residual variance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import optimize, stats

from uavrig.coords import OUTPUT_NAMES, input_from_motors
from uavrig.errors import InputError
from uavrig.identify.data import DataError, Dataset
from uavrig.identify.simulate import DEFAULT_MAX_STEP, MODEL_PARAMS, LockedModel, Simulator
from uavrig.params import Params, limits

#: |correlation| above which two estimates are reported as not separable by the data.
CORRELATION_LIMIT = 0.95
#: Smallest singular value / largest (columns scaled to unit norm) below which the Jacobian counts as rank-deficient.
RANK_TOL = 1e-6
#: Residuals needed per unknown: fewer samples than this are refused before any work.
MIN_RESIDUALS_PER_UNKNOWN = 3
_HORIZONS = (0.25, 0.5, 1.0)  # the fit is warmed up on growing parts of long records (a wrong start frequency)


class FitError(InputError, ValueError):
    """The fit cannot be set up as asked (the message says why)."""


@dataclass
class FitResult:
    """Estimates and their statistics.

    Attributes:
        estimates: Fitted physical parameters by name.
        std: Standard errors (None where the data cannot determine the parameter).
        ci95: 95 % intervals [lo, hi] (None where undetermined).
        correlation: Correlation of the estimates, name -> name -> value.
        fit_percent: NRMSE fit per output, 100 (1 - |y - y_sim| / |y - mean y|) [%].
        converged: Whether the optimizer met its tolerance.
        warnings: Non-identifiability and other warnings, one text each.
        cost: Final cost, 1/2 sum of squared residuals, each output weighted by 1 / its noise estimate.
        nuisance: Fitted initial states (and offsets) per dataset.
        params: The base parameters with the estimates in.
        simulated: Per dataset, simulated outputs (K, ny) at the estimates, with their names.

    """

    estimates: dict[str, float]
    std: dict[str, float | None]
    ci95: dict[str, list[float] | None]
    correlation: dict[str, dict[str, float]]
    fit_percent: dict[str, float]
    converged: bool
    warnings: list[str]
    cost: float
    nuisance: dict[str, dict[str, float]] = field(default_factory=dict)
    params: Params | None = None
    simulated: list[tuple[list[str], np.ndarray]] = field(default_factory=list)
    nfev: int = 0
    thrust_map: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON report (keys: estimates, std, ci95, fit_percent, correlation, converged, warnings, cost)."""
        out = {
            "estimates": self.estimates, "std": self.std, "ci95": self.ci95, "fit_percent": self.fit_percent,
            "correlation": self.correlation, "converged": self.converged, "warnings": self.warnings,
            "cost": self.cost, "nuisance": self.nuisance, "nfev": self.nfev,
        }
        if self.thrust_map is not None:
            out["thrust_map"] = self.thrust_map
        return out


def dataset_input(ds: Dataset, p: Params, thrust_map: Any = None) -> np.ndarray:
    """The input [T, M] (K, 2) of a dataset (zero when it has no input columns).

    ESC commands (``cmd_l``, ``cmd_r``) become thrusts through ``thrust_map`` (a
    :class:`uavrig.realism.actuators.ThrustMap`; the thesis's eq. 18 when None), then T, M through the mixer.
    """
    kind = ds.input_kind
    if kind is None:
        return np.zeros((len(ds), 2))
    if kind == "u":
        return np.column_stack([ds.columns["T"], ds.columns["M"]])
    if kind == "motors":
        motors = np.vstack([ds.columns["T_l"], ds.columns["T_r"]])
    else:
        from uavrig.realism.actuators import eq18

        tmap = thrust_map or eq18()
        motors = np.vstack([tmap.thrust(ds.columns["cmd_l"]), tmap.thrust(ds.columns["cmd_r"])])
    return (input_from_motors(motors, p.a1)).T


@dataclass
class _Block:
    ds: Dataset
    lm: LockedModel
    outputs: list[str]
    u: np.ndarray
    y: np.ndarray  # (K, ny)
    offsets: list[str]
    x0_guess: np.ndarray


def _initial_state(ds: Dataset, free: Sequence[str]) -> np.ndarray:
    """Initial positions from the first samples (a line fit over the first 0.1 s) and velocities from its slope."""
    n = max(3, int(np.searchsorted(ds.t, ds.t[0] + 0.1)))
    n = min(n, len(ds))
    q0, v0 = [], []
    for name in free:
        if name in ds.columns:
            c = np.polyfit(ds.t[:n] - ds.t[0], ds.columns[name][:n], 2 if n >= 5 else 1)
            q0.append(c[-1])
            v0.append(c[-2])
        else:
            q0.append(0.0)
            v0.append(0.0)
    return np.array(q0 + v0)


def _blocks(datasets: Sequence[Dataset], base: Params, fit: tuple[str, ...], offsets: Sequence[str],
            thrust_map: Any = None) -> list[_Block]:
    blocks = []
    for ds in datasets:
        lm = LockedModel(base, fit, tuple(sorted(ds.locked.items())))
        outs = [o for o in ds.outputs if o in lm.free_names]
        if not outs:
            raise FitError(f"{ds.source}: no measured output of a free joint (measured: {ds.outputs or 'none'}; "
                           f"locked: {sorted(ds.locked) or 'none'})")
        y = np.column_stack([ds.columns[o] for o in outs])
        blocks.append(_Block(ds, lm, outs, dataset_input(ds, base, thrust_map), y, [o for o in offsets if o in outs],
                             _initial_state(ds, lm.free_names)))
    return blocks


def _names(blocks: Sequence[_Block], fit: Sequence[str]) -> list[str]:
    names = list(fit)
    multi = len(blocks) > 1
    for i, b in enumerate(blocks):
        tag = f"{i + 1}:" if multi else ""
        names += [f"{tag}{n}0" for n in b.lm.free_names] + [f"{tag}{n}d0" for n in b.lm.free_names]
        names += [f"{tag}offset_{o}" for o in b.offsets]
    return names


def fit(datasets: Sequence[Dataset], fit_names: Sequence[str], base: Params | None = None, *,
        offsets: Sequence[str] = (), max_step: float = DEFAULT_MAX_STEP, max_nfev: int = 200,
        thrust_map: Any = None) -> FitResult:
    """Fit ``fit_names`` (Params names) to the datasets by output error.

    Args:
        datasets: One or several experiments (each with its own locked joints and inputs).
        fit_names: Physical parameters to estimate; the rest keep the value of ``base``.
        base: Starting values and the fixed parameters (Table 1 by default).
        offsets: Outputs that get a constant offset per dataset (a sensor zero error) as nuisance.
        max_step: Largest RK4 step of the fitting model [s].
        max_nfev: Largest number of model evaluations of each least-squares stage.
        thrust_map: The map for ESC command columns (eq. 18 when None).

    Thrust-stand records (columns ``command``, ``thrust_N``) are fitted on their own, for the map's
    coefficients ``thrust_a``, ``thrust_b``, ``thrust_d`` (:func:`fit_thrust_map`).

    Raises:
        FitError: an unknown or unfittable parameter, or too few samples for the unknowns.

    """
    base = base or Params()
    fit = tuple(dict.fromkeys(fit_names))
    stands = _check_request(datasets, fit, offsets)
    if stands:
        return fit_thrust_map(datasets, fit, base)
    blocks = _blocks(datasets, base, fit, offsets, thrust_map)
    names = _names(blocks, fit)
    _check_sample_count(blocks, fit, names)
    prob = _Problem(blocks, fit, base, max_step)
    z, lower, upper = prob.start()
    total_nfev, res, sims = 0, None, []
    stages = [f for f in _HORIZONS if f >= 1 or f * min(len(b.ds) for b in blocks) > 4 * len(names)]
    for stage, frac in enumerate(stages + [1.0]):  # the last pass re-weights by the residuals
        sims, ks = prob.simulators(frac, len(names))
        if stage == len(stages):
            prob.reweight(res.x, sims, ks)
        res = _least_squares(prob, z, sims, ks, lower, upper, max_nfev)
        z = res.x
        total_nfev += res.nfev
    assert res is not None
    return _report(res, fit, names, blocks, base, prob.pscale, prob.split, sims, total_nfev)


def _check_request(datasets: Sequence[Dataset], fit: tuple[str, ...], offsets: Sequence[str]) -> bool:
    """Refuse what cannot be fitted; True when the datasets are thrust-stand records (a fit of the map)."""
    if not fit:
        raise FitError("--fit: name at least one parameter")
    stands = [d for d in datasets if d.is_thrust_stand]
    if stands:
        if len(stands) != len(datasets):
            raise FitError("thrust-stand records and rig experiments cannot be fitted together: fit the map first, "
                           "then the rig (its cmd_l/cmd_r go through --thrust-map)")
        return True
    for n in fit:
        if n not in MODEL_PARAMS:
            raise FitError(f"--fit: '{n}' is not a parameter of the model (fittable: {', '.join(MODEL_PARAMS)})")
    for o in offsets:
        if o not in OUTPUT_NAMES:
            raise FitError(f"--offsets: unknown output '{o}' (outputs: {', '.join(OUTPUT_NAMES)})")
    return False


def _check_sample_count(blocks: Sequence[_Block], fit: tuple[str, ...], names: list[str]) -> None:
    """Refuse a fit with fewer than MIN_RESIDUALS_PER_UNKNOWN measured values per unknown."""
    m = sum(b.y.size for b in blocks)
    if m < MIN_RESIDUALS_PER_UNKNOWN * len(names):
        raise FitError(f"too few samples: {m} measured values for {len(names)} unknowns ({len(fit)} parameters "
                       f"and {len(names) - len(fit)} initial states/offsets); at least "
                       f"{MIN_RESIDUALS_PER_UNKNOWN} values per unknown are needed")


class _Problem:
    """The output-error problem: unknowns z = [parameters / scale, then per block x0 and offsets], the
    weighted residuals of every block and their Jacobian.
    """

    def __init__(self, blocks: Sequence[_Block], fit: tuple[str, ...], base: Params, max_step: float) -> None:
        self.blocks, self.fit, self.base, self.max_step = blocks, fit, base, max_step
        # the starting values: the base's, but Table 1's for one that is 0 (a damping set to 0 with --param),
        # which lies on the bound the fit keeps the parameters above
        self.p0 = np.array([getattr(base, n) if getattr(base, n) > 0 else getattr(Params(), n) for n in fit])
        self.pscale = np.where(np.abs(self.p0) > 0, np.abs(self.p0), 1.0)
        self.size = len(fit) + sum(b.lm.nx + len(b.offsets) for b in blocks)
        # weights: first the outputs' own scales, then the residuals' (one noise level per output and dataset)
        self.sigma = [np.maximum(np.ptp(b.y, axis=0), 1e-12) * 0.01 for b in blocks]

    def start(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z0, lower, upper): the starting point and the bounds of the unknowns."""
        fit, pscale = self.fit, self.pscale
        z = np.concatenate([self.p0 / pscale]
                           + [np.concatenate([b.x0_guess, np.zeros(len(b.offsets))]) for b in self.blocks])
        lower = np.full(z.size, -np.inf)
        lower[: len(fit)] = 1e-9  # physical parameters stay positive (dampings may reach ~0)
        upper = np.full(z.size, np.inf)  # ... and within the limits Params accepts (docs/model.md)
        upper[: len(fit)] = [limits(n)[1] / s for n, s in zip(fit, pscale, strict=True)]
        return z, lower, upper

    def simulators(self, frac: float, n_unknowns: int) -> tuple[list[Simulator], list[int]]:
        """The simulators of a stage that fits the first ``frac`` of each record, and their sample counts."""
        sims, ks = [], []
        for b in self.blocks:
            k = len(b.ds) if frac >= 1 else max(2 * n_unknowns, int(frac * len(b.ds)))
            k = min(k, len(b.ds))
            sims.append(Simulator(b.lm, b.ds.t[:k], b.u[:k], b.outputs, self.max_step))
            ks.append(k)
        return sims, ks

    def split(self, zv: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
        """(parameters, [(x0, offsets) per block]) of the unknowns ``zv``."""
        p = zv[: len(self.fit)] * self.pscale
        out, i = [], len(self.fit)
        for b in self.blocks:
            nx, no = b.lm.nx, len(b.offsets)
            out.append((zv[i:i + nx], zv[i + nx:i + nx + no]))
            i += nx + no
        return p, out

    def evaluate(self, zv: np.ndarray, sims: list[Simulator], ks: list[int], jac: bool) -> Any:
        """The weighted residuals at ``zv`` (and their Jacobian with ``jac``)."""
        fit, pscale = self.fit, self.pscale
        p, parts = self.split(zv)
        rs, Js, col = [], [], len(fit)
        for b, s, k, sg, (x0, off) in zip(self.blocks, sims, ks, self.sigma, parts, strict=True):
            if jac:
                Y, J = s.outputs_and_jacobian(x0, p)
            else:
                Y, J = s.outputs(x0, p), None
            Y = Y.copy()
            for j, o in enumerate(b.offsets):
                Y[:, b.outputs.index(o)] += off[j]
            w = np.repeat(1.0 / sg, k)  # residuals stacked output by output (column-major)
            rs.append((b.y[:k] - Y).T.ravel() * w)
            if jac:
                full = np.zeros((k * len(b.outputs), self.size))
                full[:, : len(fit)] = -J[:, b.lm.nx:] * pscale
                full[:, col:col + b.lm.nx] = -J[:, : b.lm.nx]
                for j, o in enumerate(b.offsets):
                    r0 = b.outputs.index(o) * k
                    full[r0:r0 + k, col + b.lm.nx + j] = -1.0
                Js.append(full * w[:, None])
            col += b.lm.nx + len(b.offsets)
        r = np.concatenate(rs)
        return (r, np.vstack(Js)) if jac else r

    def reweight(self, x: np.ndarray, sims: list[Simulator], ks: list[int]) -> None:
        """Weigh each output of each block by the RMS of its residuals at ``x`` (the last pass)."""
        r = self.evaluate(x, sims, ks, False)
        i = 0
        for bi, b in enumerate(self.blocks):
            k = len(b.ds)
            rb = r[i:i + k * len(b.outputs)].reshape(len(b.outputs), k) * self.sigma[bi][:, None]
            self.sigma[bi] = np.maximum(np.sqrt(np.mean(rb**2, axis=1)), 1e-12)
            i += rb.size


def _least_squares(prob: _Problem, z: np.ndarray, sims: list[Simulator], ks: list[int], lower: np.ndarray,
                   upper: np.ndarray, max_nfev: int) -> Any:
    """One stage: SciPy's trust-region least squares from ``z`` (residuals and Jacobian computed together)."""
    cache: dict[bytes, Any] = {}

    def fun(zv: np.ndarray) -> np.ndarray:
        key = zv.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = prob.evaluate(zv, sims, ks, True)
        return cache[key][0]

    def jacf(zv: np.ndarray) -> np.ndarray:
        fun(zv)
        return cache[zv.tobytes()][1]

    return optimize.least_squares(fun, z, jac=jacf, bounds=(lower, upper), method="trf",
                                  x_scale="jac", ftol=1e-10, xtol=1e-10, gtol=1e-10, max_nfev=max_nfev)


def _report(res: Any, fit: tuple[str, ...], names: list[str], blocks: Sequence[_Block], base: Params,
            pscale: np.ndarray, split: Any, sims: list[Simulator], nfev: int) -> FitResult:
    J = res.jac
    m, n = J.shape
    r = res.fun
    dof = max(m - n, 1)
    s2 = float(r @ r) / dof
    # scale to physical units: z_i = theta_i / pscale_i for the first len(fit) unknowns
    scale = np.ones(n)
    scale[: len(fit)] = pscale
    Jp = J / scale  # d r / d theta
    col_norm = np.linalg.norm(Jp, axis=0)
    warnings_: list[str] = []
    zero = [i for i in range(n) if col_norm[i] == 0.0]
    for i in zero:
        if i < len(fit):
            warnings_.append(f"{names[i]} does not change the simulated outputs of this data (a locked joint's "
                             "parameter?): it cannot be identified from it")
    cn = np.where(col_norm > 0, col_norm, 1.0)
    Js = Jp / cn
    U, sv, Vt = np.linalg.svd(Js, full_matrices=False)
    deficient = sv < RANK_TOL * sv[0]
    undetermined: set[int] = set(zero)
    for k in np.flatnonzero(deficient):
        v = Vt[k]
        involved = [i for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.1 and i not in zero]
        if involved:
            undetermined.update(involved)
            warnings_.append("rank-deficient Jacobian: this data cannot tell apart " +
                             ", ".join(names[i] for i in involved) +
                             " (only a combination of them changes the outputs)")
    inv_s2 = np.where(deficient, 0.0, 1.0 / np.where(sv > 0, sv, 1.0) ** 2)
    cov_s = (Vt.T * inv_s2) @ Vt  # (Js' Js)^+
    cov = s2 * cov_s / np.outer(cn, cn)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.sqrt(np.maximum(np.diag(cov_s), 1e-300))
    corr_full = cov_s / np.outer(d, d)
    # for the rank-deficient directions, the correlation of the singular direction itself tells the story
    for k in np.flatnonzero(deficient):
        v = Vt[k]
        for i in range(n):
            for j in range(n):
                if i != j and abs(v[i]) > 0.1 and abs(v[j]) > 0.1:
                    corr_full[i, j] = math.copysign(1.0, v[i] * v[j])
    tq = float(stats.t.ppf(0.975, dof))
    p_hat, parts = split(res.x)
    est = {nm: float(p_hat[i]) for i, nm in enumerate(fit)}
    std_d: dict[str, float | None] = {}
    ci: dict[str, list[float] | None] = {}
    for i, nm in enumerate(fit):
        if i in undetermined:
            std_d[nm], ci[nm] = None, None
        else:
            std_d[nm] = float(std[i])
            ci[nm] = [float(p_hat[i] - tq * std[i]), float(p_hat[i] + tq * std[i])]
    corr = {a: {b: float(np.clip(corr_full[i, j], -1, 1)) for j, b in enumerate(fit)} for i, a in enumerate(fit)}
    reported = set()
    for i in range(n):
        for j in range(i + 1, n):
            if (i < len(fit) or j < len(fit)) and abs(corr_full[i, j]) > CORRELATION_LIMIT:
                pair = (names[i], names[j])
                if any(i in s and j in s for s in [undetermined]) and i in undetermined and j in undetermined:
                    continue  # already named by the rank warning
                reported.add(pair)
                warnings_.append(f"{names[i]} and {names[j]} are strongly correlated (corr = "
                                 f"{corr_full[i, j]:+.3f}): this data can hardly tell them apart")
    if not res.success:
        warnings_.append(f"the optimizer stopped before converging: {res.message}")
    fitted = base.replace(**est)
    fitp: dict[str, float] = {}
    simulated = []
    nuisance: dict[str, dict[str, float]] = {}
    all_outputs = [o for b in blocks for o in b.outputs]
    for bi, (b, s, (x0, off)) in enumerate(zip(blocks, sims, parts, strict=True)):
        Y = s.outputs(x0, p_hat)
        for j, o in enumerate(b.offsets):
            Y[:, b.outputs.index(o)] += off[j]
        simulated.append((b.outputs, Y))
        for j, o in enumerate(b.outputs):
            key = o if all_outputs.count(o) == 1 else f"{b.ds.name or bi + 1}:{o}"
            if key in fitp:
                key = f"{bi + 1}:{o}"
            fitp[key] = nrmse_fit(b.y[:, j], Y[:, j])
        tag = b.ds.name or str(bi + 1)
        if tag in nuisance:
            tag = f"{tag}#{bi + 1}"
        nuisance[tag] = {f"{nm}0": float(x0[i]) for i, nm in enumerate(b.lm.free_names)}
        nuisance[tag].update({f"{nm}d0": float(x0[len(b.lm.free_names) + i]) for i, nm in enumerate(b.lm.free_names)})
        nuisance[tag].update({f"offset_{o}": float(off[j]) for j, o in enumerate(b.offsets)})
    return FitResult(est, std_d, ci, corr, fitp, bool(res.success), warnings_, float(res.cost), nuisance, fitted,
                     simulated, nfev)


THRUST_COEFFICIENTS: tuple[str, ...] = ("thrust_a", "thrust_b", "thrust_d")


def fit_thrust_map(datasets: Sequence[Dataset], fit_names: Sequence[str], base: Params) -> FitResult:
    """Least squares for T[kgf] = thrust_a c^2 + thrust_b c + thrust_d through thrust-stand records.

    The model is linear in the coefficients, so the least-squares solution is exact (no iterations). Names
    not fitted keep the thesis's eq. 18 values. The result's ``params`` has ``thrust_max`` set to the largest
    thrust of the fitted map over the measured commands; ``thrust_map`` has the coefficients (kgf).
    """
    from uavrig.realism.actuators import EQ18_COEFFICIENTS, KGF, QuadraticThrustMap, ThrustMapError

    bad = [n for n in fit_names if n not in THRUST_COEFFICIENTS]
    if bad:
        raise FitError(f"--fit: '{bad[0]}' is not a thrust-map coefficient; a thrust-stand record fits "
                       f"{', '.join(THRUST_COEFFICIENTS)}")
    c = np.concatenate([d.columns["command"] for d in datasets])
    y = np.concatenate([d.columns["thrust_N"] for d in datasets]) / KGF
    fixed = dict(zip(THRUST_COEFFICIENTS, EQ18_COEFFICIENTS, strict=True))
    cols = {"thrust_a": c**2, "thrust_b": c, "thrust_d": np.ones_like(c)}
    names = list(fit_names)
    if len(y) < MIN_RESIDUALS_PER_UNKNOWN * len(names):
        raise FitError(f"too few samples: {len(y)} thrust readings for {len(names)} coefficients")
    rhs = y - sum(fixed[n] * cols[n] for n in THRUST_COEFFICIENTS if n not in names)
    A = np.column_stack([cols[n] for n in names])
    coef, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    r = rhs - A @ coef
    dof = max(len(y) - len(names), 1)
    s2 = float(r @ r) / dof
    scale = np.linalg.norm(A, axis=0)
    As = A / scale
    sv = np.linalg.svd(As, compute_uv=False)
    warnings_: list[str] = []
    if sv[-1] < RANK_TOL * sv[0]:
        warnings_.append("rank-deficient: the commands do not span enough values to tell apart " + ", ".join(names))
    cov = s2 * np.linalg.pinv(A.T @ A)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.where(std > 0, std, 1.0)
    corr = cov / np.outer(d, d)
    tq = float(stats.t.ppf(0.975, dof))
    est = {n: float(v) for n, v in zip(names, coef, strict=True)}
    full = {**fixed, **est}
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                warnings_.append(f"{names[i]} and {names[j]} are strongly correlated (corr = {corr[i, j]:+.3f}): "
                                 "usual for a polynomial in an uncentred command; the thrust it predicts is still "
                                 "well determined")
    try:
        tmap = QuadraticThrustMap(full["thrust_a"], full["thrust_b"], full["thrust_d"], unit="kgf")
        peak = float(np.max(tmap.thrust(np.linspace(c.min(), c.max(), 512))))
    except ThrustMapError as exc:
        warnings_.append(f"the fitted curve is not a usable thrust map: {exc}")
        peak = base.thrust_max
    y_fit = A @ coef + (y - rhs)
    fitp = {"thrust_N": nrmse_fit(y, y_fit)}
    bounds = np.cumsum([0] + [len(d) for d in datasets])
    sims = [(["thrust_N"], (y_fit[bounds[i]:bounds[i + 1]] * KGF)[:, None]) for i in range(len(datasets))]
    return FitResult(
        estimates=est, std={n: float(s) for n, s in zip(names, std, strict=True)},
        ci95={n: [float(v - tq * s), float(v + tq * s)] for n, v, s in zip(names, coef, std, strict=True)},
        correlation={a: {b: float(corr[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
        fit_percent=fitp, converged=True, warnings=warnings_, cost=0.5 * float(r @ r),
        params=base.replace(thrust_max=peak), simulated=sims,
        thrust_map={"form": "T[kgf] = thrust_a c^2 + thrust_b c + thrust_d", **full, "unit": "kgf",
                    "peak_thrust_N": peak},
    )


def nrmse_fit(y: np.ndarray, y_sim: np.ndarray) -> float:
    """Fit [%] as MATLAB's ``compare`` reports it: 100 (1 - ||y - y_sim|| / ||y - mean(y)||)."""
    den = float(np.linalg.norm(y - np.mean(y)))
    if den == 0.0:
        return float("nan")
    return 100.0 * (1.0 - float(np.linalg.norm(y - y_sim)) / den)


def params_yaml(result: FitResult, *, sources: Sequence[str] = ()) -> str:
    """A parameter file (every Params key, loadable by ``--params``) with the intervals as comments."""
    if result.params is None:
        raise ValueError("the result has no parameters")
    lines = ["# rig parameters identified by `uavrig identify`" + (f" from {', '.join(sources)}" if sources else ""),
             "# fitted values carry their standard error and 95 % interval; the others were kept"]
    for key, value in result.params.to_dict().items():
        text = yaml.safe_dump({key: value}, default_flow_style=True).strip().strip("{}")
        if key == "thrust_max" and result.thrust_map is not None:
            m = result.thrust_map
            lines.append(f"thrust_max: {value!r}  # the fitted map's peak over the measured commands [N]")
            lines.append(f"# thrust map {m['form']}: thrust_a = {m['thrust_a']!r}, thrust_b = {m['thrust_b']!r}, "
                         f"thrust_d = {m['thrust_d']!r}")
            for n in result.estimates:
                s, ci = result.std[n], result.ci95[n]
                lines.append(f"#   {n}: +- {s:.3g} (1 sigma), 95 % CI [{ci[0]:.6g}, {ci[1]:.6g}]")
            continue
        if key in result.estimates:
            s, ci = result.std[key], result.ci95[key]
            note = (f"fitted: +- {s:.3g} (1 sigma), 95 % CI [{ci[0]:.6g}, {ci[1]:.6g}]" if s is not None and ci
                    else "fitted: NOT determined by the data (see the warnings)")
            if key in result.estimates:
                text = f"{key}: {result.estimates[key]!r}"
            lines.append(f"{text}  # {note}")
        else:
            lines.append(text)
    return "\n".join(lines) + "\n"


def write_params_yaml(path: str | Path, result: FitResult, *, sources: Sequence[str] = ()) -> None:
    """Write :func:`params_yaml` atomically."""
    from uavrig.files import atomic_write_text

    atomic_write_text(Path(path), params_yaml(result, sources=sources))


def check_locked_columns(ds: Dataset) -> None:
    """Refuse a locked joint whose measured column moves (the lock and the data disagree)."""
    for name, value in ds.locked.items():
        col = ds.columns.get(name)
        if col is not None and np.ptp(col) > 0.05 * (1.0 if name in ("x", "y") else math.pi):
            raise DataError(f"{ds.source}: column '{name}' moves by {np.ptp(col):.3g} although {name} is locked "
                            f"(at {value:g})")


def datasets_summary(datasets: Sequence[Dataset]) -> list[dict[str, Any]]:
    """One line of facts per dataset (for reports)."""
    return [{"source": d.source, "samples": len(d), "outputs": d.outputs, "locked": d.locked} for d in datasets]


def apply_locked(ds: Dataset, locked: Mapping[str, float] | None) -> Dataset:
    """The dataset with its locked joints set (command-line ``--locked`` for a bare CSV)."""
    if locked is not None:
        ds.locked = dict(locked)
    check_locked_columns(ds)
    return ds
