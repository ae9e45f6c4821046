"""No module of the package uses another module's ``_private`` name: a name with a leading underscore is
its module's own (a seam another module needs is public and documented).

The walk reads every module of ``uavrig/`` and ``controllers/`` (imports and attribute uses, inside
functions too) and fails on:

* ``from uavrig.x import _name`` (a private name of another module);
* ``something._name`` where ``something`` is not ``self`` or ``cls`` and the file defines no ``_name``
  of its own (another object's private attribute or method);
* an import of a private module (``uavrig.controllers._linear``) from outside its own package.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Folder -> the import name it has (controllers/ is installed as uavrig.controllers).
PACKAGES = {"uavrig": "uavrig", "controllers": "uavrig.controllers"}
#: Underscore names that are public API of the standard library (namedtuple's, sys's, os's, argparse's).
STDLIB_API = {"_replace", "_asdict", "_fields", "_make", "_field_defaults", "_getframe", "_exit", "_SubParsersAction"}


def _module_name(path: Path) -> str:
    for folder, name in PACKAGES.items():
        base = ROOT / folder
        if path.is_relative_to(base):
            parts = [name, *path.relative_to(base).with_suffix("").parts]
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def _own_private_names(tree: ast.AST) -> set[str]:
    """The private names a file defines itself (functions, classes, attributes it sets, variables, arguments)."""
    names = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(n.name)
        elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
            names.add(n.attr)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            names.add(n.id)
        elif isinstance(n, ast.arg):
            names.add(n.arg)
        elif isinstance(n, ast.alias):
            names.add((n.asname or n.name).split(".")[0])
    return {x for x in names if x.startswith("_")}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _private_module_outside(module: str, importer: str) -> bool:
    """True when ``module`` has a private part and ``importer`` is not inside the package that holds it."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if _private(part):
            owner = ".".join(parts[:i])
            return not (importer == owner or importer.startswith(owner + "."))
    return False


def private_reach(source: str, module: str, filename: str = "<string>") -> list[str]:
    """Every use of another module's private name in ``source`` (the code of ``module``), one line each."""
    tree = ast.parse(source, filename=filename)
    own = _own_private_names(tree)
    found = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Attribute) and _private(n.attr):
            if isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"):
                continue
            if n.attr not in own and n.attr not in STDLIB_API:
                found.append(f"{filename}:{n.lineno} .{n.attr}")
        elif isinstance(n, ast.ImportFrom) and n.module and n.module.split(".")[0] in ("uavrig", "controllers"):
            if _private_module_outside(n.module, module):
                found.append(f"{filename}:{n.lineno} from {n.module}")
            found += [f"{filename}:{n.lineno} import {a.name}" for a in n.names if _private(a.name)]
        elif isinstance(n, ast.Import):
            found += [f"{filename}:{n.lineno} import {a.name}" for a in n.names
                      if a.name.startswith("uavrig.") and _private_module_outside(a.name, module)]
    return found


def test_the_walk_finds_every_kind_of_reach() -> None:
    code = ("from uavrig.nmpc.ocp import _weights\nimport uavrig.controllers._linear\n"
            "def f(plant):\n    return plant._motors, self_._x\n")
    found = private_reach(code, "uavrig.sim")
    assert sorted(f.split(" ", 1)[1] for f in found) == ["._motors", "._x", "import _weights",
                                                         "import uavrig.controllers._linear"], found
    ok = ("from uavrig.controllers._linear import check_keys\nclass A:\n    def f(self):\n"
          "        return self._x\n_cache = {}\ndef g(o):\n    o._cache = 1\n    return o._cache\n")
    assert private_reach(ok, "uavrig.controllers.lqr") == []  # its own package's private module, its own names


def test_no_module_uses_another_modules_private_name() -> None:
    found = []
    for folder in PACKAGES:
        for path in sorted((ROOT / folder).rglob("*.py")):
            found += private_reach(path.read_text(), _module_name(path), str(path.relative_to(ROOT)))
    assert not found, found
