"""Starting the render worker: the parent side of offscreen rendering.

MuJoCo chooses its OpenGL backend once, when ``mujoco`` is first imported, from the ``MUJOCO_GL``
environment variable (``import mujoco`` already imports the backend's modules: PyOpenGL's EGL
bindings for ``egl``; with ``osmesa`` and no libOSMesa installed the import itself fails). The
simulation imports MuJoCo long before anyone asks for a video, and it must not load any GL for
that. So frames are rendered in a separate worker process (``python -m uavrig.render.worker.main``)
that is started with ``MUJOCO_GL`` set before anything imports MuJoCo:

* ``egl`` first (Mesa's software EGL on a CPU machine, the GPU elsewhere), then ``osmesa``; a
  ``MUJOCO_GL`` set by the user is tried first.
* A backend that cannot start (import or context creation fails) makes the worker exit with
  :data:`~uavrig.render.base.BACKEND_FAILED`; the next one is tried. When none starts,
  :class:`~uavrig.render.base.RenderBackendError` says what was tried and what to install.
* When the caller is interrupted (Ctrl-C) the worker is stopped with SIGTERM and waited for: it
  closes its encoder and removes its partial output first.

This module imports only the standard library and :mod:`uavrig.render.base`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from uavrig.errors import EXIT_OK
from uavrig.render.base import BACKEND_FAILED, RenderBackendError, RenderError, Track

BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Headless OpenGL backends tried in this order (after a ``MUJOCO_GL`` set by the user)."""

INSTALL_HINT = (
    "Offscreen rendering needs EGL or OSMesa. On Debian/Ubuntu install EGL with "
    "'apt-get install libegl1 libgl1-mesa-dri' (Mesa's software renderer works without a GPU), "
    "or OSMesa with 'apt-get install libosmesa6'; then run again (or pick one with MUJOCO_GL=egl|osmesa)."
)


def backend_candidates(env: Mapping[str, str] | None = None) -> list[str]:
    """GL backends to try, in order: the user's ``MUJOCO_GL`` (if set), then :data:`BACKENDS`."""
    env = os.environ if env is None else env
    user = env.get("MUJOCO_GL", "").strip().lower()
    out = [user] if user else []
    return out + [b for b in BACKENDS if b not in out]


def run_worker(job: Mapping[str, Any], tracks: Iterable[Track], *, env: Mapping[str, str] | None = None) -> Path:
    """Run a render job in a fresh process, trying each GL backend of :func:`backend_candidates`.

    Args:
        job: Job description (``kind`` "video" or "frames" and its options; see uavrig.render.worker.main).
        tracks: The tracks the job renders.
        env: Environment for the worker (default: this process's).

    Returns:
        The job's folder (a temporary directory that holds the job's outputs, e.g. ``frames.npz``);
        the caller removes it.

    Raises:
        RenderBackendError: when no backend could start, naming each one tried and its error.
        RenderError: when the worker failed for another reason (its error output is included).

    """
    import shutil

    base_env = dict(os.environ if env is None else env)
    workdir = Path(tempfile.mkdtemp(prefix="uavrig-render-"))
    try:
        return _run_worker(job, tracks, base_env, workdir)
    except BaseException:
        shutil.rmtree(workdir, ignore_errors=True)
        raise


def _run_worker(job: Mapping[str, Any], tracks: Iterable[Track], base_env: dict[str, str], workdir: Path) -> Path:
    paths = [str(tr.save(workdir / f"track{i}.npz")) for i, tr in enumerate(tracks)]
    status = workdir / "status.json"
    (workdir / "job.json").write_text(json.dumps({**job, "tracks": paths, "status": str(status)}))
    tried: list[str] = []
    # From a source checkout, the worker imports this very uavrig, also when it is importable only
    # through this process's sys.path (an installed uavrig is found by the same interpreter anyway).
    root = Path(__file__).resolve().parents[2]
    extra = str(root) if (root / "pyproject.toml").is_file() else ""
    pythonpath = os.pathsep.join(p for p in (extra, base_env.get("PYTHONPATH", "")) if p)
    for backend in backend_candidates(base_env):
        child_env = {**base_env, "MUJOCO_GL": backend}
        if pythonpath:
            child_env["PYTHONPATH"] = pythonpath
        if backend in ("egl", "osmesa"):
            child_env["PYOPENGL_PLATFORM"] = backend
        else:
            child_env.pop("PYOPENGL_PLATFORM", None)
        status.unlink(missing_ok=True)
        proc = _run_child(
            [sys.executable, "-m", "uavrig.render.worker.main", str(workdir / "job.json")],
            env=child_env, quiet=not job.get("progress"),
        )
        if proc.returncode == EXIT_OK:
            return workdir
        info = json.loads(status.read_text()) if status.exists() else {}
        if proc.returncode == BACKEND_FAILED:
            tried.append(f"  MUJOCO_GL={backend}: {info.get('error', 'failed to start')}")
            continue
        detail = info.get("error") or (proc.stderr or proc.stdout or "").strip()[-3000:]
        raise RenderError(f"rendering failed (MUJOCO_GL={backend}, exit code {proc.returncode}): {detail}")
    raise RenderBackendError(
        "no OpenGL backend could start for offscreen rendering:\n" + "\n".join(tried) + "\n" + INSTALL_HINT
    )


def _run_child(argv: list[str], *, env: dict[str, str], quiet: bool) -> subprocess.CompletedProcess[str]:
    """Run the worker; when this process is interrupted (Ctrl-C, or any error), stop the worker with
    SIGTERM and wait for it, so that it closes its encoder and removes its partial output before the
    caller cleans up (the worker is killed if it has not stopped after 10 s).
    """
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE if quiet else None,
                            text=True)
    try:
        out, err = proc.communicate()
    except BaseException:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)
