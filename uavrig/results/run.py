"""A closed-loop run's result: time series, metrics and metadata in one object, saved and loaded again
without loss.

On disk a result is a folder with

* ``series.npz``: every array (float64 as computed, so a loaded result is bit-for-bit the saved one);
  the per-step controller values are stored as ``values/<key>``;
* ``metrics.json``: the metrics (:mod:`uavrig.results.metrics`); ``null`` where a quantity is undefined;
* ``meta.json``: scenario, controller, preset, settings, parameters, Ts, physics step, seed,
  estimator label, whether the run is complete and why not.

Plots, tables and videos are made from a saved result without running again.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.params import Params

SERIES_FILE = "series.npz"
METRICS_FILE = "metrics.json"
META_FILE = "meta.json"
_VALUES_PREFIX = "values/"



def _series(grid: str, width: int | None, dtype: str = "float") -> Any:
    """A :class:`RunResult` array field: on the ``grid`` "sample" (K rows) or "fine" (F rows), with
    ``width`` columns (None: one value a row) and numpy ``dtype``. The series lists below are derived
    from these declarations (written once, here).
    """
    return field(metadata={"grid": grid, "width": width, "dtype": dtype})


@dataclass
class RunResult:
    """Everything a closed-loop run produced. K samples at the controller rate Ts, F fine samples.

    Attributes:
        t: Sample times (K,) [s], t_k = k Ts.
        x: True state at the samples (K, 8), thesis order.
        y: Measurement given to the controller (K, 4) [x, y, theta, phi] (after noise and quantization).
        x_hat: The controller's state estimate (K, 8); NaN where it reports none.
        x_int: The controller's integrator state (K, 2); NaN where it reports none.
        reference: Reference [x_ref, y_ref] at the samples (K, 2) [m].
        u_cmd: Input the controller asked for (K, 2) [T N, M N m].
        u_applied: Input the clipped motors gave (K, 2), held for one period.
        motors: Applied motor thrusts [T_l, T_r] (K, 2) [N].
        compute_time: Wall time of each ``controller.step`` call (K,) [s].
        status: Controller status per sample (K,) strings ("ok", "fallback", "failed").
        saturated: Whether a motor command was clipped at that sample (K,) bool.
        values: Per-step values the controller logged (StepInfo.values), each (K,), NaN where missing.
        t_fine: Fine time grid (F,) [s] (every physics step or every 10 ms at most), for rendering.
        x_fine: True state on the fine grid (F, 8).
        reference_fine: Reference on the fine grid (F, 2), as the controller saw it (held between samples).
        metrics: Metrics (see :mod:`uavrig.results.metrics`), JSON-compatible.
        meta: Run description: scenario, controller, preset, settings, params, Ts, physics_timestep,
            integrator, seed, estimator, complete, end_reason, message, events.

    """

    t: np.ndarray = _series("sample", None)
    x: np.ndarray = _series("sample", 8)
    y: np.ndarray = _series("sample", 4)
    x_hat: np.ndarray = _series("sample", 8)
    x_int: np.ndarray = _series("sample", 2)
    reference: np.ndarray = _series("sample", 2)
    u_cmd: np.ndarray = _series("sample", 2)
    u_applied: np.ndarray = _series("sample", 2)
    motors: np.ndarray = _series("sample", 2)
    compute_time: np.ndarray = _series("sample", None)
    status: np.ndarray = _series("sample", None, "str")
    saturated: np.ndarray = _series("sample", None, "bool")
    t_fine: np.ndarray = _series("fine", None)
    x_fine: np.ndarray = _series("fine", 8)
    reference_fine: np.ndarray = _series("fine", 2)
    values: dict[str, np.ndarray] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ convenience
    @property
    def diverged(self) -> bool:
        """True when the run ended early because the loop diverged."""
        return bool(self.metrics.get("diverged", self.meta.get("end_reason") == "diverged"))

    @property
    def complete(self) -> bool:
        """True when the run reached the scenario's duration."""
        return bool(self.meta.get("complete", True))

    @property
    def params(self) -> Params:
        """The rig parameters of the run (``meta["params"]``; Table 1 values for any key it lacks)."""
        return params_from_meta(self.meta.get("params"))

    def __repr__(self) -> str:
        """One line: scenario, controller / preset, samples, simulated time, how it ended."""
        meta, m = self.meta, self.metrics
        label = meta.get("controller", "?") + (f" / {meta['preset']}" if meta.get("preset") else "")
        end = meta.get("end_reason") or ("completed" if self.complete else "ended")
        span = float(self.t_fine[-1]) if np.size(self.t_fine) else 0.0
        err = (m.get("final_error") or {}) if isinstance(m, Mapping) else {}
        tail = ""
        if isinstance(err, Mapping) and err.get("x") is not None and err.get("y") is not None:
            tail = f", final error x {err['x'] * 1e3:.1f} mm, y {err['y'] * 1e3:.1f} mm"
        return (f"RunResult({meta.get('scenario', '?')!r}, {label!r}, {np.size(self.t)} samples, "
                f"{span:.2f} of {float(meta.get('duration', span)):g} s, {end}{tail})")

    # ------------------------------------------------------------------ files
    def save(self, folder: str | Path) -> Path:
        """Write series.npz, metrics.json and meta.json into ``folder`` (created if needed); returns it.

        The files are written atomically (:func:`uavrig.files.atomic_folder`): on any failure or
        Ctrl-C the folder keeps its old contents. Other files in ``folder`` are left alone.
        """
        from uavrig.files import atomic_folder

        folder = Path(folder)
        arrays = {name: np.asarray(getattr(self, name)) for name in ARRAY_FIELDS}
        arrays["status"] = np.asarray(self.status, dtype=str)
        for key, arr in self.values.items():
            arrays[_VALUES_PREFIX + key] = np.asarray(arr)
        metrics_text = json.dumps(to_jsonable(self.metrics), indent=2, allow_nan=False) + "\n"
        meta_text = json.dumps(to_jsonable(self.meta), indent=2, allow_nan=False) + "\n"
        # all three written aside and moved in together, meta.json last: an interrupted save leaves
        # the folder as it was, and a reader never finds a meta.json beside a half-written series
        with atomic_folder(folder, last=META_FILE) as tmp:
            np.savez(tmp / SERIES_FILE, **arrays)
            (tmp / METRICS_FILE).write_text(metrics_text)
            (tmp / META_FILE).write_text(meta_text)
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> RunResult:
        """Read a result written by :meth:`save`.

        Raises:
            FileNotFoundError: when ``folder`` lacks one of the three files.

        """
        folder = Path(folder)
        for name in (SERIES_FILE, METRICS_FILE, META_FILE):
            if not (folder / name).is_file():
                raise FileNotFoundError(f"{folder}: not a saved run ({name} is missing)")
        # the file opened here, so that a damaged one (np.load raising) is closed too
        with open(folder / SERIES_FILE, "rb") as fh, np.load(fh, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
        missing = [n for n in ARRAY_FIELDS if n not in data]
        if missing:
            raise ValueError(f"{folder / SERIES_FILE}: arrays {missing} are missing")
        values = {k[len(_VALUES_PREFIX):]: v for k, v in data.items() if k.startswith(_VALUES_PREFIX)}
        kwargs: dict[str, Any] = {n: data[n] for n in ARRAY_FIELDS}
        return cls(
            **kwargs,
            values=values,
            metrics=json.loads((folder / METRICS_FILE).read_text()),
            meta=json.loads((folder / META_FILE).read_text()),
        )

    def equals(self, other: RunResult, *, timing: bool = True) -> bool:
        """True when every array is identical (NaN equal to NaN), and metrics and meta are equal.

        ``timing=False`` leaves out what depends on the clocks (``compute_time``, the values of
        :data:`WALL_CLOCK_VALUES`, and the metrics made from them), so
        that two runs of the same scenario and seed compare equal.
        """
        wall_values = () if timing else WALL_CLOCK_VALUES
        wall_metrics = () if timing else WALL_CLOCK_METRICS
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name == "compute_time" and not timing:
                continue
            if f.name == "values":
                keys_a = set(a) - set(wall_values)
                if keys_a != set(b) - set(wall_values) or not all(_same(a[k], b[k]) for k in keys_a):
                    return False
            elif f.name in ("metrics", "meta"):
                ja = {k: v for k, v in to_jsonable(a).items() if k not in wall_metrics}
                jb = {k: v for k, v in to_jsonable(b).items() if k not in wall_metrics}
                if ja != jb:
                    return False
            elif not _same(a, b):
                return False
        return True


#: Array fields of :class:`RunResult`, in the order they are saved (from the fields' declarations).
ARRAY_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RunResult) if "grid" in f.metadata)
#: The series on the sample grid (K rows): what the closed loop logs at each controller step.
SAMPLE_SERIES: tuple[str, ...] = tuple(f.name for f in fields(RunResult) if f.metadata.get("grid") == "sample")
#: The series on the fine grid (F rows).
FINE_SERIES: tuple[str, ...] = tuple(f.name for f in fields(RunResult) if f.metadata.get("grid") == "fine")


def sample_log(n: int, *, skip: tuple[str, ...] = ("status",)) -> dict[str, np.ndarray]:
    """Preallocated arrays for ``n`` samples of each :data:`SAMPLE_SERIES` (zeros of its width and
    dtype), e.g. for the closed loop's log; ``skip`` names series the caller keeps otherwise.
    """
    out: dict[str, np.ndarray] = {}
    for f in fields(RunResult):
        if f.metadata.get("grid") != "sample" or f.name in skip:
            continue
        width = f.metadata["width"]
        out[f.name] = np.zeros((n,) if width is None else (n, width), dtype=f.metadata["dtype"])
    return out


def params_from_meta(values: Mapping[str, Any] | None, *, source: str = "meta.json: params") -> Params:
    """The rig parameters saved in a run's meta (``meta["params"]``): Table 1 values for the keys it
    lacks, each given key checked; an unknown key is refused (``ParamsError`` naming it), since a
    run whose parameters cannot be rebuilt exactly must not be drawn or analysed with others.
    The one way to rebuild ``Params`` from a saved run (the renderer uses it too).
    """
    return Params().with_overrides(dict(values or {}), source=source)


#: Per-step values and metrics that depend on the wall or CPU clock (left out by ``equals(timing=False)``).
WALL_CLOCK_VALUES: tuple[str, ...] = ("solve_time_ms", "solve_cpu_ms", "step_time_ms", "feedback_time_ms",
                                      "qp_time_ms", "budget_overrun")
WALL_CLOCK_METRICS: tuple[str, ...] = ("compute_time_ms", "solve_time_ms", "budget_overruns")


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
        return False
    if a.dtype.kind == "f":
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a, b))


def to_jsonable(obj: Any) -> Any:
    """A JSON-compatible copy: numpy scalars and arrays to Python numbers and lists, NaN/inf to None."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        items = sorted(obj) if isinstance(obj, (set, frozenset)) else obj
        return [to_jsonable(v) for v in items]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)
