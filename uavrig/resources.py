"""Where the built-in models and scenarios live, from a checkout and from an installed wheel.

In a checkout they are the top-level ``models/`` and ``scenarios/`` folders; a wheel carries copies
under ``uavrig/_data/`` (see ``[tool.setuptools.package-dir]`` in pyproject.toml).
"""

from __future__ import annotations

import os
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
