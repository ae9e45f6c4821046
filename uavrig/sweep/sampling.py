"""Samples of a sweep: the values of the uncertain quantities, and the resolved scenario of each.

The random quantities take one coordinate each of a point in the unit cube, drawn by

* ``random``: each draw i from its own generator, ``SeedSequence(seed, spawn_key=(i,))``, so draw i
  is the same whatever the number of draws (``--samples`` only cuts the list);
* ``sobol``: a scrambled Sobol' sequence (``scipy.stats.qmc.Sobol``), whose first n points are the
  same for any number of draws (balance properties hold best for a power of 2);
* ``lhs``: a Latin hypercube (``scipy.stats.qmc.LatinHypercube``), stratified for the given count.

and mapped to the quantity's value through its inverse distribution function. Each draw is crossed
with every point of the grid quantities: sample k = draw k // G at grid point k % G (G grid points).
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

import numpy as np

from uavrig.registry import merge_settings
from uavrig.sweep.paths import with_values
from uavrig.sweep.spec import ControllerVariant, Sweep

_SEED_TAG = 0x5EED  # separates the runs' seeds from the sampler's draws


def _qmc_engine(kind: str, d: int, seed: int) -> Any:
    from scipy.stats import qmc

    cls = qmc.Sobol if kind == "sobol" else qmc.LatinHypercube
    kwargs: dict[str, Any] = {"scramble": True} if kind == "sobol" else {}
    try:
        return cls(d, rng=np.random.default_rng(seed), **kwargs)
    except TypeError:  # scipy < 1.15 names it seed
        return cls(d, seed=np.random.default_rng(seed), **kwargs)


def unit_draws(sweep: Sweep) -> np.ndarray:
    """The points in the unit cube, (draws, number of random quantities)."""
    d = sum(q.random for q in sweep.quantities)
    n = sweep.samples
    if d == 0:
        return np.zeros((n, 0))
    if sweep.method == "random":
        return np.array([np.random.default_rng(np.random.SeedSequence(sweep.seed, spawn_key=(i,))).random(d)
                         for i in range(n)])
    engine = _qmc_engine(sweep.method, d, sweep.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Sobol's "not a power of 2" note
        return np.asarray(engine.random(n))


def _plain(value: Any) -> Any:
    """NumPy scalars as Python ones (so that YAML and JSON write them as numbers)."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def sample_values(sweep: Sweep) -> list[dict[str, Any]]:
    """The value of every quantity for each sample (key path -> value), in sample order."""
    U = unit_draws(sweep)
    grid = sweep.grid
    out: list[dict[str, Any]] = []
    for i in range(sweep.samples):
        col = 0
        drawn: dict[str, Any] = {}
        for q in sweep.quantities:
            if q.random:
                drawn[q.path] = _plain(q.value(float(U[i, col])))
                col += 1
            elif q.dist == "fixed":
                drawn[q.path] = copy.deepcopy(q.args["value"])
        for point in grid:
            values = {q.path: drawn[q.path] if q.path in drawn else _plain(point[q.path]) for q in sweep.quantities}
            out.append(values)
    return out


def run_seed(sweep: Sweep, k: int) -> int | None:
    """The seed of sample k's run: derived from the sweep's seed and k, or None to keep the base's."""
    if sweep.seeds == "base":
        return None
    return int(np.random.SeedSequence([sweep.seed, _SEED_TAG, k]).generate_state(1)[0])


def sample_scenario(sweep: Sweep, k: int, values: dict[str, Any], variant: ControllerVariant | None = None,
                    *, choice_key: str | None = None) -> dict[str, Any]:
    """Sample k as a scenario mapping: the base with ``values`` set, its seed, and (with ``variant``) the
    controller's preset and settings under ``controllers.<choice_key or variant.controller>``.
    """
    data = with_values(sweep.base, values)
    seed = run_seed(sweep, k)
    if seed is not None:
        data["seed"] = seed
    data["name"] = f"{sweep.name}-{k}"
    data["description"] = f"sample {k} of the sweep {sweep.name}"
    if variant is not None:
        # the variant's preset replaces the base scenario's choice for this controller; without a
        # preset, the base's choice is kept and the variant's settings are merged over its settings
        key = choice_key or variant.controller
        old = dict((data.get("controllers") or {}).get(key) or {})
        entry: dict[str, Any] = {}
        if variant.preset is not None:
            entry["preset"] = variant.preset
            settings = dict(variant.settings)
        else:
            if old.get("preset") is not None:
                entry["preset"] = old["preset"]
            settings = dict(merge_settings(old.get("settings") or {}, variant.settings))
        if settings:
            entry["settings"] = copy.deepcopy(settings)
        data["controllers"] = {key: entry}
    return data


__all__ = ["unit_draws", "sample_values", "sample_scenario", "run_seed"]
