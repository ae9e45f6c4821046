"""What decides a result: fingerprints of runs, so that a saved result is reused only when nothing
that decides it has changed.

A run is decided by

* the **resolved scenario**: every field of the :class:`~uavrig.scenario.schema.Scenario` object (duration,
  reference, initial state, sensors, disturbances, parameters, seed, Ts, physics step, integrator,
  ... and any field added later), not the text it was read from; an in-code scenario, or one changed
  with ``dataclasses.replace``, is fingerprinted by what it holds;
* the **controller**: its name, its class, the preset and the resolved settings;
* the **rig parameters** (also inside the scenario; listed on their own for readers);
* the **code**: a hash of uavrig's own source files (``uavrig/`` and ``controllers/``) and of the
  MuJoCo model files, computed once per process; the versions of the libraries that compute
  (Python, NumPy, SciPy, MuJoCo, CasADi, python-control);
* a **plugin's code**: for ``path/to/file.py:Class`` the file's contents, and for a class defined in
  another module (re-exported by that file, or a ``module:Class`` or an installed plugin outside
  uavrig) that module's file too. A class that has no source file (typed into a notebook) gets a
  fingerprint of its own that matches nothing, so its runs are never reused.

:func:`stamp_resolved` gives the hex digest (stored as ``meta["fingerprint"]`` of every run, with a
digest per part in ``meta["fingerprint_parts"]``, so that a message can say what changed) from
what :func:`uavrig.sim.resolve` returns; :func:`uavrig.sim.run_fingerprint` from a scenario and a
controller name (this module does not import the closed loop: the loop imports it). Helper
modules that a plugin file imports from beside it are not followed: a change there is seen only when
the run is made with ``--fresh``.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import inspect
import json
import sys
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: Version of the fingerprint's recipe: a change of what is hashed changes every fingerprint.
RECIPE = 1

#: Libraries whose versions decide numbers.
LIBRARIES: tuple[str, ...] = ("numpy", "scipy", "mujoco", "casadi", "control")

#: Scenario fields that do not decide a run: the text it was read from and where it was found.
_SCENARIO_IGNORED = ("raw", "source")

_PKG = Path(__file__).resolve().parents[1]  # the uavrig package folder


def canonical(obj: Any) -> Any:
    """A JSON-compatible, deterministic form of ``obj`` that keeps every value exactly.

    Dataclasses become their type name and fields, mappings are sorted by key, floats are written
    with ``float.hex`` (exact, and NaN, inf and -0.0 kept apart), arrays with their dtype and shape.
    An object of no known kind gets a random token, so that it matches nothing (never a false reuse).
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, enum.Enum):
        return {"__enum__": f"{type(obj).__qualname__}.{obj.name}"}
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return {"__float__": obj.hex()}
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        np = None  # type: ignore[assignment]
    if np is not None:
        if isinstance(obj, np.ndarray):
            return {"__array__": str(obj.dtype), "shape": list(obj.shape),
                    "data": [canonical(v) for v in obj.ravel().tolist()]}
        if isinstance(obj, np.generic):
            return canonical(obj.item())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {"__type__": f"{type(obj).__module__}.{type(obj).__qualname__}"}
        for f in dataclasses.fields(obj):
            out[f.name] = canonical(getattr(obj, f.name))
        # class-level data a dataclass may carry (e.g. a reference's ``kind``) decides nothing new
        return out
    if isinstance(obj, Mapping):
        return {"__map__": sorted(([json.dumps(canonical(k), sort_keys=True), canonical(v)]
                                   for k, v in obj.items()), key=lambda kv: kv[0])}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return {"__set__": sorted(json.dumps(canonical(v), sort_keys=True) for v in obj)}
    if isinstance(obj, Path):
        return {"__path__": str(obj)}
    return {"__unknown__": f"{type(obj).__module__}.{type(obj).__qualname__}", "token": uuid.uuid4().hex}


def digest(data: Any) -> str:
    """SHA-256 hex digest of the canonical JSON of ``data``."""
    text = json.dumps(canonical(data), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _tree_digest(roots: list[tuple[str, Path, tuple[str, ...]]]) -> str:
    h = hashlib.sha256()
    for label, root, patterns in roots:
        if not root.is_dir():
            continue
        files = sorted({p for pat in patterns for p in root.rglob(pat) if p.is_file() and "__pycache__" not in p.parts})
        for p in files:
            h.update(f"{label}/{p.relative_to(root).as_posix()}\0".encode())
            h.update(p.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


@functools.cache
def source_digest() -> str:
    """Hash of uavrig's own code: the ``.py`` files of ``uavrig/`` and ``controllers/`` and the MuJoCo
    model files (computed once per process: a few milliseconds).
    """
    from uavrig.resources import models_dir

    roots: list[tuple[str, Path, tuple[str, ...]]] = [("uavrig", _PKG, ("*.py",))]
    # the plugins are uavrig.controllers; in a checkout they live in controllers/, outside uavrig/
    import importlib.util

    found = importlib.util.find_spec("uavrig.controllers")
    ctrl_dir = Path(found.origin).resolve().parent if found is not None and found.origin else None
    if ctrl_dir is not None and _PKG not in ctrl_dir.parents:
        roots.append(("controllers", ctrl_dir, ("*.py",)))
    try:
        roots.append(("models", models_dir(), ("*.xml",)))
    except FileNotFoundError:
        pass
    return _tree_digest(roots)


@functools.cache
def library_versions() -> dict[str, str]:
    """Versions of Python and of :data:`LIBRARIES` (those installed), computed once per process."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": sys.version.split()[0]}
    for name in LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _inside_package(path: Path) -> bool:
    roots = [_PKG]
    mod = sys.modules.get("uavrig.controllers")
    if mod is not None and getattr(mod, "__file__", None):
        roots.append(Path(mod.__file__).resolve().parent)
    return any(path == r or r in path.parents for r in roots)


def controller_code(spec: Any, cls: type | None = None) -> dict[str, Any]:
    """What identifies a controller's code outside uavrig's own sources (part of a run's fingerprint).

    Args:
        spec: How the controller was named: a registered name, ``path/to/file.py:Class``,
            ``module:Class``, or the class itself.
        cls: The class (looked up from ``spec`` when None).

    Returns:
        ``{"class": "module:Qualname", "files": {path: sha256, ...}}``; a class without a source file
        gets a random ``"unhashable"`` token instead (its runs are never reused).

    """
    if cls is None:
        if inspect.isclass(spec):
            cls = spec
        else:
            from uavrig.registry import load_controller_class

            cls = load_controller_class(spec)
    files: dict[str, str] = {}
    if isinstance(spec, str) and ":" in spec:
        where = spec.rpartition(":")[0]
        if where.endswith(".py") or "/" in where or "\\" in where:
            p = Path(where).expanduser().resolve()
            if p.is_file():
                files[str(p)] = _file_digest(p)
    out: dict[str, Any] = {"class": f"{cls.__module__}:{cls.__qualname__}"}
    module = sys.modules.get(cls.__module__)
    mod_file = getattr(module, "__file__", None)
    if mod_file:
        p = Path(mod_file).resolve()
        if p.is_file() and not _inside_package(p):
            files[str(p)] = _file_digest(p)
    elif not files:
        try:
            out["source"] = hashlib.sha256(inspect.getsource(cls).encode()).hexdigest()
        except (OSError, TypeError):
            out["unhashable"] = uuid.uuid4().hex
    out["files"] = files
    return out


def scenario_description(scenario: Any) -> dict[str, Any]:
    """Every field of a resolved scenario that decides a run (all but :data:`_SCENARIO_IGNORED`)."""
    if dataclasses.is_dataclass(scenario):
        return {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)
                if f.name not in _SCENARIO_IGNORED}
    return {"scenario": scenario}


def describe_resolved(
    scenario: Any, cls: type, *, name: str, spec: Any, preset: str | None, settings: Mapping[str, Any],
) -> dict[str, Any]:
    """The data a run's fingerprint hashes, from what :func:`uavrig.sim.resolve` returned."""
    params = getattr(scenario, "params", None)
    return {
        "recipe": RECIPE,
        "scenario": scenario_description(scenario),
        "params": params.to_dict() if hasattr(params, "to_dict") else params,
        "controller": {"name": name, "preset": preset or "", "settings": dict(settings),
                       "code": controller_code(spec, cls)},
        "uavrig_source": source_digest(),
        "libraries": library_versions(),
    }


#: What :func:`fingerprint_parts` names, in the words a message uses.
PART_WORDS: dict[str, str] = {
    "scenario": "scenario", "params": "parameters", "controller": "controller, preset or settings",
    "uavrig_source": "uavrig's code", "libraries": "library versions", "recipe": "fingerprint recipe",
}


def fingerprint_parts(description: Mapping[str, Any]) -> dict[str, str]:
    """A digest per part of a run's description (see :func:`describe_resolved`); the run's
    fingerprint is the digest of these, so a changed fingerprint can say which part changed.
    """
    parts = {k: digest(v) for k, v in description.items() if k != "controller"}
    ctrl = dict(description.get("controller", {}))
    code = ctrl.pop("code", None)
    parts["controller"] = digest(ctrl)
    parts["controller_code"] = digest(code)
    return dict(sorted(parts.items()))


def changed_parts(old: Mapping[str, str] | None, new: Mapping[str, str]) -> list[str]:
    """Which parts differ between two :func:`fingerprint_parts` (in words; all when ``old`` is missing)."""
    words = {**PART_WORDS, "controller_code": "controller's code"}
    if not old:
        return ["unknown (the saved run has no fingerprint)"]
    return [words.get(k, k) for k in new if old.get(k) != new[k]]


def fingerprint_of_parts(parts: Mapping[str, str]) -> str:
    """The fingerprint from :func:`fingerprint_parts`."""
    return digest(dict(parts))


def fingerprint_resolved(
    scenario: Any, cls: type, *, name: str, spec: Any, preset: str | None, settings: Mapping[str, Any],
) -> str:
    """A run's fingerprint from what :func:`uavrig.sim.resolve` returned (no second resolution)."""
    desc = describe_resolved(scenario, cls, name=name, spec=spec, preset=preset, settings=settings)
    return fingerprint_of_parts(fingerprint_parts(desc))


def stamp_resolved(
    scenario: Any, cls: type, *, name: str, spec: Any, preset: str | None, settings: Mapping[str, Any],
) -> dict[str, Any]:
    """``{"fingerprint": ..., "fingerprint_parts": {...}}`` of a resolved run: what
    :func:`uavrig.sim.run` stores in every run's meta (and :func:`uavrig.sim.run_fingerprint` gives
    from a scenario and a controller name).
    """
    parts = fingerprint_parts(describe_resolved(scenario, cls, name=name, spec=spec, preset=preset,
                                                settings=settings))
    return {"fingerprint": fingerprint_of_parts(parts), "fingerprint_parts": parts}


__all__ = [
    "canonical",
    "changed_parts",
    "fingerprint_of_parts",
    "fingerprint_parts",
    "controller_code",
    "describe_resolved",
    "digest",
    "fingerprint_resolved",
    "library_versions",
    "stamp_resolved",
    "scenario_description",
    "source_digest",
]
