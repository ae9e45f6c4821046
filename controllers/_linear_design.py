"""Pure design functions of the linear controllers: arrays in, gains out (as in python-control).

python-control is imported inside the functions that use it (it takes seconds to import), so
loading a controller class to read its presets stays fast.

Pole placement (Tits-Yang, with repeated poles split when needed and the achieved eigenvalues
checked), discrete LQR and the steady-state Kalman gain, on the augmented model of thesis eq. 35
(:func:`uavrig.controllers._linear_law.augment`). Used by :mod:`uavrig.controllers.pole_placement` and
:mod:`uavrig.controllers.lqr`; the conventions are described in ``docs/controllers.md``.
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
from uavrig.controllers._linear_law import augment

__all__ = ["POLE_TOL", "REPEAT_SPLIT", "augment", "clear_place_cache", "kalman_gain", "lqr_gain", "match_poles",
           "observer_gain_place", "place_cache_info", "place_poles", "split_repeated"]

# Largest distance between a requested and an achieved pole that a design accepts. Tits-Yang gives a
# pole repeated up to rank(B) times independent eigenvectors (well-conditioned: the thesis presets land
# within ~1e-9); split copies of a pole repeated more often form a near-defective cluster whose
# eigenvalues eig() resolves only to ~1e-6. 1e-5 is above both and far below any dynamic effect.
POLE_TOL = 1e-5
# Relative spacing used to split a pole repeated more often than the input rank allows (see place_poles):
# 0.1 %, e.g. 0.9 -> 0.9009, small for the dynamics yet large enough to keep the cluster well-conditioned.
REPEAT_SPLIT = 1e-3
# Placements kept per process (see _place): a sweep's worker designs the same (model, poles) for every
# sample whose rig parameters are those of the last one; a few dozen entries of a 2 x 10 gain are nothing.
PLACE_CACHE_SIZE = 64
_place_cache: OrderedDict[tuple, np.ndarray] = OrderedDict()
_place_stats = {"hits": 0, "misses": 0}


def match_poles(achieved: np.ndarray, requested: np.ndarray) -> float:
    """Largest distance between requested poles and achieved eigenvalues, matched one to one (greedy).

    Args:
        achieved: Achieved eigenvalues (n,).
        requested: Requested poles (n,).

    """
    left = list(np.asarray(achieved, dtype=complex))
    worst = 0.0
    for p in sorted(np.asarray(requested, dtype=complex), key=lambda z: (z.real, z.imag)):
        i = int(np.argmin([abs(p - z) for z in left]))
        worst = max(worst, abs(p - left.pop(i)))
    return worst


def split_repeated(poles: np.ndarray, max_mult: int, *, spacing: float = REPEAT_SPLIT) -> np.ndarray:
    """Move copies of a pole repeated more than ``max_mult`` times apart by a tiny amount.

    ``control.place`` (Tits-Yang) places a pole at most rank(B) times. Extra copies are moved
    radially by ``spacing * j`` (j = 1, 2, ...) of their modulus (or by ``spacing * j`` at the
    origin), which keeps a conjugate pair a conjugate pair. Poles with an allowed multiplicity are
    returned unchanged.

    Args:
        poles: Requested poles (n,).
        max_mult: Largest multiplicity the placement accepts (rank of B).
        spacing: Relative size of the split.

    Returns:
        Poles (n,) with no value repeated more than ``max_mult`` times.

    """
    out = np.asarray(poles, dtype=complex).copy()
    seen: dict[complex, int] = {}
    for i, p in enumerate(out):
        key = complex(round(p.real, 12), round(p.imag, 12))
        count = seen.get(key, 0)
        seen[key] = count + 1
        extra = count - max_mult + 1
        if extra > 0:
            scale = abs(p) if abs(p) > 0 else 1.0
            out[i] = p * (1 + spacing * extra) if abs(p) > 0 else p + spacing * extra * scale
    return out


def place_poles(A: np.ndarray, B: np.ndarray, poles: Sequence[complex], *, what: str = "poles") -> np.ndarray:
    """State-feedback gain K with eig(A - B K) = poles, by ``control.place`` (Tits-Yang), checked.

    Repeated poles: Tits-Yang accepts a pole up to rank(B) times (the augmented rig model has two
    inputs, so the thesis's double poles 0, 0 and 0.9, 0.9 go through unchanged); copies beyond that
    are split by :func:`split_repeated` (0.1 % per extra copy). Its "convergence was not reached" warning concerns the
    robustness measure it optimizes (eigenvector conditioning), not where the poles land, so it is
    silenced here and the achieved eigenvalues are checked instead. The same arrays are placed once
    per process (a copy of the first result is returned again: see :func:`_place`).

    Args:
        A: State matrix (n, n).
        B: Input matrix (n, m).
        poles: Requested poles (n,), closed under complex conjugation.
        what: Name used in error messages.

    Returns:
        K (m, n).

    Raises:
        ValueError: when the poles cannot be placed or land farther than :data:`POLE_TOL` away.

    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    p = np.asarray(poles, dtype=complex)
    if p.shape != (A.shape[0],):
        raise ValueError(f"{what}: expected {A.shape[0]} poles, got {p.size}")
    rank = int(np.linalg.matrix_rank(B))
    p_used = split_repeated(p, rank)
    K = _place(A, B, p_used, what)
    err = match_poles(np.linalg.eigvals(A - B @ K), p_used)
    if not err <= POLE_TOL:
        raise ValueError(f"{what}: placed eigenvalues are {err:.2e} away from the requested poles")
    return K


def _array_key(a: np.ndarray) -> tuple:
    """Everything about an array that the placement sees: dtype, shape, memory order and every bit."""
    return (a.dtype.str, a.shape, a.flags.c_contiguous, a.flags.f_contiguous, a.tobytes(order="A"))


def _place(A: np.ndarray, B: np.ndarray, p: np.ndarray, what: str) -> np.ndarray:
    """``control.place(A, B, p)``, computed once per process for the same arrays (bit for bit).

    scipy's Tits-Yang stops at its iteration limit (30) on the rig's models without meeting its own
    tolerance, and its result depends on the number of iterations, so the gain cannot be had with fewer
    of them; but it is a pure function of the arrays, so a placement asked for again (every sample of a
    sweep whose parameters are those of the one before, every run of ``uavrig sim`` in one process) is
    the gain computed the first time. The key holds every bit, the shape, dtype and memory order of A, B
    and the poles; python-control and scipy cannot change inside a process. A copy is returned, always
    C-contiguous: scipy hands out a strided view (the real part of a complex array), and a matrix
    product with a strided gain rounds differently from one with a contiguous gain, so a miss and a hit
    must give the same memory layout, not only the same values.
    """
    key = (_array_key(A), _array_key(B), _array_key(p))
    hit = _place_cache.get(key)
    if hit is not None:
        _place_cache.move_to_end(key)
        _place_stats["hits"] += 1
        return hit.copy()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Convergence was not reached")
        try:
            import control  # here, not at the top: importing python-control takes seconds

            K = np.ascontiguousarray(control.place(A, B, p), dtype=float)
        except ValueError as exc:
            raise ValueError(f"{what}: pole placement failed ({exc})") from exc
    _place_stats["misses"] += 1
    _place_cache[key] = K.copy()
    while len(_place_cache) > PLACE_CACHE_SIZE:
        _place_cache.popitem(last=False)
    return K


def clear_place_cache() -> None:
    """Forget every placement kept by :func:`place_poles` (and reset the counts of :func:`place_cache_info`)."""
    _place_cache.clear()
    _place_stats.update(hits=0, misses=0)


def place_cache_info() -> dict[str, int]:
    """``hits``, ``misses`` (placements computed) and ``size`` of :func:`place_poles`'s per-process cache."""
    return {**_place_stats, "size": len(_place_cache)}


def observer_gain_place(A: np.ndarray, C: np.ndarray, poles: Sequence[complex]) -> np.ndarray:
    """Luenberger gain L (n, p) with eig(A - L C) = poles, by duality: L = place(A', C', poles)'."""
    return place_poles(np.asarray(A).T, np.asarray(C).T, poles, what="observer poles").T


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR by ``control.dlqr``: K (m, n) and the Riccati solution P (n, n) (thesis eq. 46-47)."""
    import control

    K, P, _ = control.dlqr(np.asarray(A, float), np.asarray(B, float), np.asarray(Q, float), np.asarray(R, float))
    return np.asarray(K, dtype=float), np.asarray(P, dtype=float)


def kalman_gain(
    A: np.ndarray, C: np.ndarray, Q_e: np.ndarray, R_e: np.ndarray, G: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gain for x+ = A x + B u + G w, y = C x + v (thesis eq. 48-50), predictor form.

    Uses ``control.dlqe``; its gain is the predictor-form gain L = A P C' (C P C' + R_e)^-1 with P the
    a-priori error covariance solving P = A P A' - A P C' (C P C' + R_e)^-1 C P A' + G Q_e G'.

    Args:
        A: State matrix (n, n).
        C: Output matrix (p, n).
        Q_e: Process-noise covariance (q, q).
        R_e: Measurement-noise covariance (p, p).
        G: Noise input matrix (n, q); identity (process noise on every state) by default.

    Returns:
        L (n, p) and P (n, n).

    """
    A = np.asarray(A, dtype=float)
    G = np.eye(A.shape[0]) if G is None else np.asarray(G, dtype=float)
    import control

    L, P, _ = control.dlqe(A, G, np.asarray(C, float), np.asarray(Q_e, float), np.asarray(R_e, float))
    return np.asarray(L, dtype=float), np.asarray(P, dtype=float)
