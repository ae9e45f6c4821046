"""Built-in models and scenarios are found from a checkout and from an installed wheel."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from uavrig import resources

ROOT = Path(__file__).resolve().parents[1]


def test_found_from_the_checkout():
    assert resources.models_dir() == ROOT / "models"
    assert resources.scenarios_dir() == ROOT / "scenarios"


def test_found_inside_an_installed_package(tmp_path, monkeypatch):
    # an installed wheel has no top-level folders, only uavrig/_data/ (pyproject force-include)
    pkg = tmp_path / "site" / "uavrig"
    for name in ("models", "scenarios"):
        (pkg / "_data" / name).mkdir(parents=True)
    monkeypatch.setattr(resources, "_PKG", pkg)
    assert resources.models_dir() == pkg / "_data" / "models"
    assert resources.scenarios_dir() == pkg / "_data" / "scenarios"


def test_missing_data_gives_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(resources, "_PKG", tmp_path / "uavrig")
    with pytest.raises(FileNotFoundError, match="reinstall uavrig"):
        resources.models_dir()


def test_wheel_carries_models_and_scenarios(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "-w", str(tmp_path), str(ROOT)],
        check=True, timeout=300,
    )
    (wheel,) = tmp_path.glob("uavrig-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "uavrig/_data/models/rig.xml" in names and "uavrig/_data/models/scene.xml" in names
    assert any(n.startswith("uavrig/_data/scenarios/") and n.endswith(".yaml") for n in names)
    assert "controllers/__init__.py" in names
