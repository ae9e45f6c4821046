"""Where the built-in models and scenarios live, from a checkout and from an installed wheel.

In a checkout they are the top-level ``models/`` and ``scenarios/`` folders; a wheel carries copies
under ``uavrig/_data/`` (see ``[tool.setuptools.package-dir]`` in pyproject.toml).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    for candidate in (_PKG.parent / name, _PKG / "_data" / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"uavrig's built-in '{name}' folder was not found next to the package ({_PKG.parent / name}) "
        f"nor inside it ({_PKG / '_data' / name}); reinstall uavrig"
    )


def models_dir() -> Path:
    """Folder holding rig.xml and scene.xml."""
    return _find("models")


def scenarios_dir() -> Path:
    """Folder holding the built-in scenario YAML files."""
    return _find("scenarios")


def scene_path() -> Path:
    """The MJCF scene (rig + floor, lights, cameras, reference marker)."""
    return models_dir() / "scene.xml"


def rig_path() -> Path:
    """The MJCF rig (model only)."""
    return models_dir() / "rig.xml"


def display_path(path: Path) -> str:
    """How messages show a file: relative to the working folder when it is below it, else as given."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return rel if not rel.startswith("..") else str(path)


def builtin_files(folder: Path) -> dict[str, Path]:
    """The YAML files of ``folder`` by name (their stem), sorted."""
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def looks_like_path(text: str) -> bool:
    """Whether ``text`` names a file (a YAML ending or a folder separator) rather than a built-in name."""
    return text.endswith((".yaml", ".yml")) or "/" in text or os.sep in text


def builtin_or_path(text: str, builtins: Callable[[], Mapping[str, Path]], *, what: str,
                    error: type[Exception]) -> Path:
    """The file that ``text`` names: a path as given (``~`` expanded), or the built-in ``what`` of that name.

    Args:
        text: A built-in name (``scenario3``) or a path (see :func:`looks_like_path`).
        builtins: Lists the built-in files by name; called only for a name.
        what: How the message names the kind ("scenario", "sweep", ...).
        error: The exception type raised for an unknown name (the message lists the built-in ones).

    """
    if looks_like_path(text):
        return Path(text).expanduser()
    found = builtins()
    if text not in found:
        raise error(f"unknown {what} '{text}'; built-in {what}s: {', '.join(found) or 'none'} "
                    "(or give a path to a YAML file)")
    return found[text]
