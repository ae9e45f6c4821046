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
    # an installed wheel has no top-level folders, only uavrig/_data/ (pyproject's package-dir)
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


def _build_wheel(out: Path) -> Path:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "-w", str(out), str(ROOT)],
        check=True, timeout=300,
    )
    (wheel,) = out.glob("uavrig-*.whl")
    return wheel


def _tracked(folder: str) -> list[str]:
    out = subprocess.run(["git", "ls-files", folder], cwd=ROOT, capture_output=True, text=True, check=True)
    return [line for line in out.stdout.splitlines() if line]


def test_wheel_carries_every_package_file_and_no_top_level_controllers(tmp_path):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked files cannot be listed")
    names = set(zipfile.ZipFile(_build_wheel(tmp_path)).namelist())
    assert "uavrig/_data/models/rig.xml" in names and "uavrig/_data/models/scene.xml" in names
    assert any(n.startswith("uavrig/_data/scenarios/") and n.endswith(".yaml") for n in names)
    expected = {f for f in _tracked("uavrig")}
    expected |= {"uavrig/" + f for f in _tracked("controllers")}
    missing = sorted(expected - names)
    assert not missing, f"files the wheel leaves out (add their package to pyproject.toml): {missing}"
    assert not [n for n in names if n.startswith("controllers/")], "a top-level controllers package in the wheel"


@pytest.mark.slow
def test_a_fresh_venv_from_the_wheel_runs_sim_with_no_top_level_controllers(tmp_path):
    """``pip install`` of the wheel into a new venv: ``uavrig sim scenario3 --ctrl lqr`` runs from it, and
    no top-level ``controllers`` package is importable there (the plugins are ``uavrig.controllers``)."""
    wheel = _build_wheel(tmp_path / "wheel")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(wheel)], check=True, timeout=900)
    probe = ("import importlib.util as u; print(u.find_spec('controllers') is None, "
             "u.find_spec('uavrig.controllers.lqr').origin)")
    out = subprocess.run([str(py), "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True)
    no_top, origin = out.stdout.split()
    assert no_top == "True" and str(venv) in origin, out.stdout
    run = subprocess.run([str(venv / "bin" / "uavrig"), "sim", "scenario3", "--ctrl", "lqr", "--out",
                          str(tmp_path / "run")], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "run" / "metrics.json").is_file()


def test_the_editable_install_maps_the_plugins_to_the_checkout(tmp_path):
    """The development install (``make venv``: ``pip install -e``) imports ``uavrig.controllers`` from the
    checkout's controllers/ folder, and no top-level ``controllers`` outside the checkout."""
    probe = ("import importlib.util as u; print(u.find_spec('controllers') is None, "
             "u.find_spec('uavrig.controllers.lqr').origin)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True)
    no_top, origin = out.stdout.split()
    if ROOT not in Path(origin).parents:
        pytest.skip(f"uavrig is not installed from this checkout in editable mode ({origin})")
    assert no_top == "True"
    assert Path(origin) == ROOT / "controllers" / "lqr.py"


def test_make_demo_says_what_it_installs_before_the_quiet_install(tmp_path):
    # `make demo` on a fresh clone spends about a minute in a quiet pip install: it says so first
    import shutil

    if shutil.which("make") is None:
        pytest.skip("no make")
    venv = tmp_path / "v"
    out = subprocess.run(["make", "-n", "demo", f"VENV={venv}"], cwd=Path(__file__).parents[1], capture_output=True,
                         text=True, check=True).stdout.splitlines()
    pip = next(i for i, line in enumerate(out) if "pip install --quiet -e" in line)
    assert any(line.startswith("echo ") and "installing uavrig" in line for line in out[:pip]), out
