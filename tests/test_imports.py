"""The package's import graph: no cycles, and the contract modules stay cheap to import."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Folder -> the import name it has (controllers/ is installed as uavrig.controllers).
PACKAGES = {"uavrig": "uavrig", "controllers": "uavrig.controllers"}


def _modules() -> dict[str, Path]:
    out = {}
    for folder, name in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = [name, *path.relative_to(ROOT / folder).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The package modules ``name`` imports anywhere in its body (functions too; not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_pkg else name.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in known else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {m for m in found if m in known and m != name}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports."""
    known = _modules()
    return {name: _imports(name, path, known) for name, path in known.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return sorted(out)


def test_the_graph_sees_imports_of_every_kind() -> None:
    """The walker itself: top-level, function-level, relative and ``from pkg import module`` imports."""
    g = import_graph()
    assert "uavrig.coords" in g["uavrig.controller"] or "uavrig.params" in g["uavrig.controller"]
    assert "uavrig.model.linearize" not in g["uavrig.controller"]  # a TYPE_CHECKING import only
    assert "uavrig.controllers._linear_law" in g["uavrig.controllers._linear"]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


#: Cycles known to be on their way out; any other cycle fails test_no_new_import_cycles at once.
KNOWN_CYCLES: list[list[str]] = []


def _text(found: list[list[str]]) -> str:
    return "modules that import each other (directly or through others): " + "; ".join(
        " <-> ".join(c) for c in found)


def test_no_new_import_cycles() -> None:
    found = [c for c in cycles(import_graph()) if c not in KNOWN_CYCLES]
    assert not found, _text(found)


@pytest.mark.xfail(bool(KNOWN_CYCLES), strict=False,
                   reason="known cycles remain: " + "; ".join(" <-> ".join(c) for c in KNOWN_CYCLES))
def test_no_import_cycles() -> None:
    found = cycles(import_graph())
    assert not found, _text(found)


def test_contract_modules_import_no_heavy_library() -> None:
    """A plugin's contract, the registry, scenarios and validation load neither MuJoCo, python-control nor CasADi."""
    code = ("import sys; import uavrig.controller, uavrig.registry, uavrig.scenario.schema, uavrig.validate, "
            "uavrig.controllers._linear_law; print(sorted(m for m in ('mujoco', 'control', 'casadi', 'scipy') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_nothing_imports_the_plugins_by_their_folder_name() -> None:
    """The plugins are ``uavrig.controllers`` (installed so); ``import controllers`` works only by accident,
    from the checkout's root, and gives a second copy of every plugin module."""
    offenders = []
    for folder in ("uavrig", "controllers", "tests", "tools", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
                offenders += [f"{path.relative_to(ROOT)}:{node.lineno}" for n in names
                              if n == "controllers" or n.startswith("controllers.")]
    assert not offenders, offenders


#: The layers of docs/architecture.md: the foundations import nothing above them; the capabilities built
#: on the loop are imported by nothing below them; the command line by nothing but itself.
FOUNDATIONS = {"uavrig.params", "uavrig.coords", "uavrig.timegrid", "uavrig.validate", "uavrig.resources",
               "uavrig.files", "uavrig.progress", "uavrig.errors"}
CAPABILITIES = ("uavrig.sweep", "uavrig.tune", "uavrig.hil", "uavrig.envs", "uavrig.deploy", "uavrig.thesis",
                "uavrig.margins", "uavrig.identify")


def _under(module: str, packages: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in packages)


def layer_violations(g: dict[str, set[str]]) -> list[str]:
    """The imports of ``g`` that go against the layers, as "importer -> imported"."""
    above = CAPABILITIES + ("uavrig.cli",)
    wrong = [f"{m} -> {x}" for m in sorted(FOUNDATIONS & set(g)) for x in sorted(g[m])
             if x not in FOUNDATIONS | {"uavrig"}]
    wrong += [f"{m} -> {x}" for m in sorted(g) if not _under(m, above) for x in sorted(g[m]) if _under(x, above)]
    wrong += [f"{m} -> {x}" for m in sorted(g) if _under(m, CAPABILITIES) for x in sorted(g[m])
              if _under(x, ("uavrig.cli",))]
    return wrong


def test_the_layers_import_only_downwards() -> None:
    wrong = layer_violations(import_graph())
    assert not wrong, "imports against the layers: " + "; ".join(wrong)
    # the rule itself: each kind of upward import is found
    assert layer_violations({"uavrig.files": {"uavrig.rig"}, "uavrig.rig": {"uavrig.sweep.run"},
                             "uavrig.sweep.run": {"uavrig.cli.common"}, "uavrig.tune.study": {"uavrig.sweep"}}) == [
        "uavrig.files -> uavrig.rig", "uavrig.rig -> uavrig.sweep.run", "uavrig.sweep.run -> uavrig.cli.common"]
