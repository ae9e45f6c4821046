"""What decides a result: fingerprints of runs, so that a saved result is reused only when nothing
that decides it has changed.

A run is decided by

* the **resolved scenario**: every field of the :class:`~uavrig.scenario.schema.Scenario` object (duration,
  reference, initial state, sensors, disturbances, parameters, seed, Ts, physics step, integrator,
  ... and any field added later), not the text it was read from; an in-code scenario, or one changed
  with ``dataclasses.replace``, is fingerprinted by what it holds;
* the **controller**: its name, its class, the preset and the resolved settings;
* the **rig parameters** (also inside the scenario; listed on their own for readers);
* the **code**: uavrig's own modules that the run imports (:func:`import_closure` follows every
  import statement of ``uavrig.sim`` and of the controller's module, from their source, without
  importing anything) and the MuJoCo model files, each by :func:`code_digest`: its syntax tree
  without docstrings, so a comment, a docstring or a module the run does not import (the sweep's
  report, the command line) changes nothing; the versions of the libraries that compute (Python,
  NumPy, SciPy, MuJoCo, CasADi, python-control);
* a **plugin's code**: for ``path/to/file.py:Class`` the file, for a class defined in another module
  (re-exported by that file, or a ``module:Class`` or an installed plugin outside uavrig) that
  module's file too, and every module of the plugin's own they import (found beside the plugin file
  or in a folder of ``PYTHONPATH``), each by its code. A class that has no source file (typed into a
  notebook) gets a fingerprint of its own that matches nothing, so its runs are never reused.

:func:`stamp_resolved` gives the hex digest (stored as ``meta["fingerprint"]`` of every run, with a
digest per part in ``meta["fingerprint_parts"]``, so that a message can say what changed) from
what :func:`uavrig.sim.resolve` returns; :func:`uavrig.sim.run_fingerprint` from a scenario and a
controller name (this module does not import the closed loop: the loop imports it).
``meta["fingerprint_files"]`` holds a short digest of each of those files, so that a refused reuse
names the file that changed (:func:`changed_parts`).
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import functools
import hashlib
import inspect
import json
import sys
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: Version of the fingerprint's recipe: a change of what is hashed changes every fingerprint.
RECIPE = 2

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


#: What :func:`_parsed` found per (path, modification time, size): each file is parsed once a process.
_PARSED: dict[tuple[str, int, int], tuple[str, tuple[tuple[int, str, tuple[str, ...]], ...]]] = {}


def _strip_docstrings(tree: ast.AST) -> None:
    """Remove the docstring of the module and of every class and function (they decide no number)."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]


def _parsed(path: Path) -> tuple[str, tuple[tuple[int, str, tuple[str, ...]], ...]]:
    """(code digest, the import statements as (level, module, names)) of a file, parsed once per version."""
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    hit = _PARSED.get(key)
    if hit is not None:
        return hit
    data = path.read_bytes()
    try:
        tree = ast.parse(data, filename=str(path)) if path.suffix == ".py" else None
    except (SyntaxError, ValueError):
        tree = None
    if tree is None:
        out: tuple[str, tuple[tuple[int, str, tuple[str, ...]], ...]] = (hashlib.sha256(data).hexdigest(), ())
    else:
        imports: list[tuple[int, str, tuple[str, ...]]] = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                imports += [(0, a.name, ()) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                imports.append((node.level, node.module or "", tuple(a.name for a in node.names if a.name != "*")))
        _strip_docstrings(tree)
        out = (hashlib.sha256(ast.dump(tree, annotate_fields=False).encode()).hexdigest(), tuple(imports))
    _PARSED[key] = out
    return out


def code_digest(path: str | Path) -> str:
    """SHA-256 of what a file does: for Python source its syntax tree without docstrings (comments,
    docstrings, blank lines and layout change nothing), for any other file (or source that does not
    parse) its bytes.
    """
    return _parsed(Path(path))[0]


def _imported_names(path: Path, module: str, is_package: bool) -> list[str]:
    """Every module name the file imports anywhere (at the top or inside a function), absolute;
    ``from a import b`` gives ``a`` and ``a.b`` (b may be a submodule).
    """
    package = module if is_package else module.rpartition(".")[0]
    names: list[str] = []
    for level, mod, froms in _parsed(path)[1]:
        if level:
            parts = package.split(".") if package else []
            if not parts or level - 1 >= len(parts):
                continue  # a relative import outside any package (a file plugin's): nothing to follow
            base = ".".join(parts[:len(parts) - (level - 1)] + ([mod] if mod else []))
        else:
            base = mod
        if base:
            names.append(base)
            names += [f"{base}.{n}" for n in froms]
    return names


def _controllers_dir() -> Path | None:
    """The folder of the built-in plugins (``uavrig.controllers``: ``controllers/`` in a checkout)."""
    mod = sys.modules.get("uavrig.controllers")
    if mod is not None and getattr(mod, "__file__", None):
        return Path(mod.__file__).resolve().parent
    import importlib.util

    found = importlib.util.find_spec("uavrig.controllers")
    return Path(found.origin).resolve().parent if found is not None and found.origin else None


def _package_roots() -> list[tuple[str, Path, str]]:
    """(module prefix, its folder, its label in messages) of uavrig's own code, longest prefix first."""
    out = []
    ctrl = _controllers_dir()
    if ctrl is not None:
        out.append(("uavrig.controllers", ctrl, "controllers"))
    out.append(("uavrig", _PKG, "uavrig"))
    return out


def _module_file(name: str, user_dirs: Sequence[Path]) -> tuple[Path, bool] | None:
    """The source file of module ``name`` (``a/b.py`` or ``a/b/__init__.py``) and whether it is a package:
    uavrig's own modules in their folders, any other in the first of ``user_dirs`` that has it.
    """
    for prefix, folder, _ in _package_roots():
        if name == prefix or name.startswith(prefix + "."):
            rest = name[len(prefix):].lstrip(".")
            candidates = [(folder, rest)]
            break
    else:
        if name.partition(".")[0] == "uavrig":
            return None
        candidates = [(d, name) for d in user_dirs]
    for folder, rest in candidates:
        rel = Path(*rest.split(".")) if rest else Path()
        if rest:
            f = folder / rel.parent / f"{rel.name}.py"
            if f.is_file():
                return f.resolve(), False
        init = folder / rel / "__init__.py"
        if init.is_file():
            return init.resolve(), True
    return None


def _user_dirs(extra: Sequence[Path] = ()) -> list[Path]:
    """Where a plugin's own modules are found: ``extra`` (the plugin file's folder), then the entries of
    ``sys.path`` that hold neither the standard library nor installed packages (``PYTHONPATH=.``).
    """
    import sysconfig

    installed = {Path(p).resolve() for p in {sysconfig.get_path(k) for k in ("stdlib", "platstdlib", "purelib",
                                                                             "platlib")} if p}
    out: list[Path] = [Path(p).resolve() for p in extra]
    for entry in sys.path:
        p = Path(entry or ".").resolve()
        if (p.is_dir() and p not in out and "site-packages" not in p.parts
                and not any(p == q or q in p.parents for q in installed)):
            out.append(p)
    return out


def import_closure(modules: Sequence[str] = (), files: Sequence[Path] = (), *,
                   user_dirs: Sequence[Path] = ()) -> dict[Path, str]:
    """The source files that importing ``modules`` and running ``files`` can import, found from the
    source (every import statement counts, those inside functions too; nothing is imported): uavrig's
    own modules, and other modules found in ``user_dirs`` (a plugin's folder, the path's own folders).

    Returns:
        {file: module name} (a file of ``files`` under its stem).

    """
    found: dict[Path, str] = {}
    seen: set[str] = set()
    todo = list(modules)
    for f in files:
        p = Path(f).resolve()
        found[p] = p.stem
        todo += _imported_names(p, "", False)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        where = _module_file(name, user_dirs)
        if where is None:
            continue
        path, is_pkg = where
        found[path] = name
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # its packages run first
        todo += [n for n in _imported_names(path, name, is_pkg) if n not in seen]
    return found


#: What a closed-loop run imports to compute, beside its controller's module: the loop and all it reaches.
RUN_MODULES: tuple[str, ...] = ("uavrig.sim",)


def _own_label(path: Path) -> str | None:
    """A file of uavrig's own code as messages name it (``uavrig/rig.py``, ``controllers/lqr.py``), else None."""
    for _, folder, label in _package_roots():
        if path == folder or folder in path.parents:
            return f"{label}/{path.relative_to(folder).as_posix()}"
    return None


def _inside_package(path: Path) -> bool:
    return _own_label(path) is not None


@functools.cache
def source_files(modules: tuple[str, ...] = RUN_MODULES) -> dict[str, str]:
    """``{file: code digest}`` of uavrig's own code that importing ``modules`` reaches (see
    :func:`import_closure`) and of the MuJoCo model files (their bytes); computed once per process.
    """
    from uavrig.resources import models_dir

    out: dict[str, str] = {}
    for p in import_closure(modules):
        label = _own_label(p)
        if label is not None:
            out[label] = code_digest(p)
    try:
        for p in sorted(models_dir().glob("*.xml")):
            out[f"models/{p.name}"] = code_digest(p)
    except FileNotFoundError:
        pass
    return dict(sorted(out.items()))


@functools.cache
def source_digest(modules: tuple[str, ...] = RUN_MODULES) -> str:
    """Hash of uavrig's own code that decides what ``modules`` compute (:func:`source_files`): a comment,
    a docstring or a module they do not import changes nothing. Computed once per process.
    """
    return digest(source_files(tuple(modules)))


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


def controller_code(spec: Any, cls: type | None = None) -> dict[str, Any]:
    """What identifies a controller's code outside uavrig's own sources (part of a run's fingerprint).

    Args:
        spec: How the controller was named: a registered name, ``path/to/file.py:Class``,
            ``module:Class``, or the class itself.
        cls: The class (looked up from ``spec`` when None).

    Returns:
        ``{"class": "module:Qualname", "files": {path: code digest, ...}}``: the plugin file, the
        module that defines the class, and every module of the plugin's own that they import (found
        beside the plugin file or in a folder of ``PYTHONPATH``, see :func:`import_closure`); a class
        without a source file gets a random ``"unhashable"`` token instead (its runs are never reused).

    """
    if cls is None:
        if inspect.isclass(spec):
            cls = spec
        else:
            from uavrig.registry import load_controller_class

            cls = load_controller_class(spec)
    roots: list[Path] = []
    if isinstance(spec, str) and ":" in spec:
        where = spec.rpartition(":")[0]
        if where.endswith(".py") or "/" in where or "\\" in where:
            p = Path(where).expanduser().resolve()
            if p.is_file():
                roots.append(p)
    out: dict[str, Any] = {"class": f"{cls.__module__}:{cls.__qualname__}"}
    module = sys.modules.get(cls.__module__)
    mod_file = getattr(module, "__file__", None)
    if mod_file:
        p = Path(mod_file).resolve()
        if p.is_file() and not _inside_package(p) and p not in roots:
            roots.append(p)
    elif not roots:
        try:
            out["source"] = hashlib.sha256(inspect.getsource(cls).encode()).hexdigest()
        except (OSError, TypeError):
            out["unhashable"] = uuid.uuid4().hex
    found = import_closure(files=roots, user_dirs=_user_dirs([p.parent for p in roots])) if roots else {}
    out["files"] = {str(p): code_digest(p) for p in sorted(found) if not _inside_package(p)}
    return out


def controller_modules(cls: type) -> tuple[str, ...]:
    """The module of a controller class when it is one of uavrig's own (for :func:`source_files`), else ()."""
    module = sys.modules.get(cls.__module__)
    mod_file = getattr(module, "__file__", None)
    return (cls.__module__,) if mod_file and _inside_package(Path(mod_file).resolve()) else ()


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
        "uavrig_source": source_files(RUN_MODULES + controller_modules(cls)),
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


def code_files(description: Mapping[str, Any]) -> dict[str, str]:
    """Each file of a run's code (uavrig's and the controller's) with a short digest of its content:
    what a message names when a code part of the fingerprint changed (``meta["fingerprint_files"]``).
    """
    files = dict(description.get("uavrig_source") or {})
    files.update(((description.get("controller") or {}).get("code") or {}).get("files") or {})
    return {k: v[:16] for k, v in sorted(files.items())}


def changed_files(old: Mapping[str, str] | None, new: Mapping[str, str] | None) -> list[str]:
    """The files that differ between two :func:`code_files` (changed, added or gone), by name."""
    old, new = dict(old or {}), dict(new or {})
    return [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]


def changed_parts(old: Mapping[str, str] | None, new: Mapping[str, str], *,
                  old_files: Mapping[str, str] | None = None, new_files: Mapping[str, str] | None = None,
                  ) -> list[str]:
    """Which parts differ between two :func:`fingerprint_parts` (in words; all when ``old`` is missing);
    a code part names its changed files when both :func:`code_files` are given.
    """
    words = {**PART_WORDS, "controller_code": "controller's code"}
    if not old:
        return ["unknown (the saved run has no fingerprint)"]
    files = changed_files(old_files, new_files) if old_files is not None and new_files is not None else []
    out = []
    for k in new:
        if old.get(k) == new[k]:
            continue
        text = words.get(k, k)
        own = [f for f in files if (k == "uavrig_source") == (not Path(f).is_absolute())]
        if k in ("uavrig_source", "controller_code") and own:
            more = f" and {len(own) - 5} more" if len(own) > 5 else ""
            text += f" ({', '.join(own[:5])}{more})"
        out.append(text)
    return out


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
    """``{"fingerprint": ..., "fingerprint_parts": {...}, "fingerprint_files": {...}}`` of a resolved run: what
    :func:`uavrig.sim.run` stores in every run's meta (and :func:`uavrig.sim.run_fingerprint` gives
    from a scenario and a controller name).
    """
    desc = describe_resolved(scenario, cls, name=name, spec=spec, preset=preset, settings=settings)
    parts = fingerprint_parts(desc)
    return {"fingerprint": fingerprint_of_parts(parts), "fingerprint_parts": parts,
            "fingerprint_files": code_files(desc)}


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
    "source_files",
    "code_digest",
    "code_files",
    "changed_files",
    "controller_modules",
    "import_closure",
    "RUN_MODULES",
]
