"""Compiled CasADi functions, cached on disk and keyed by a hash of their generated C code.

:func:`compiled` (or :func:`compiled_many`, several functions in one library) generates C for a
function, hashes the source together with the CasADi version, the compiler and its flags, and looks
for a shared library of that hash in the cache directory. Only a miss pays the build (tens of seconds
for a long horizon); a message on stderr says when one is under way. The generated C contains every
number built into the problem (horizon, integrator, weights, input set; the rig parameters too unless
they are an input of the functions, the NMPC's ``parametric`` build), so any change of those gives a
new key and a stale artifact can never be picked up.

Cache directory: ``$UAVRIG_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/uavrig``, else ``~/.cache/uavrig``.
Compiler: ``$CC`` if set, else the first of ``gcc``, ``cc``, ``clang`` on PATH; flags ``-O3
-march=native`` when the compiler accepts them (checked once per process by compiling an empty
file), else ``-O2``. The key then also holds the CPU's identity (``-march=native`` code may not run on
another CPU sharing the cache directory). With none (or with
``UAVRIG_NO_COMPILE=1``) the functions run uncompiled in CasADi's virtual machine: everything works,
slower (docs/nmpc.md), and a note on stderr says so once.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

#: Flags for the shared library: optimised for this CPU (checked with :func:`build_flags`).
DEFAULT_FLAGS: tuple[str, ...] = ("-O3", "-march=native", "-fPIC", "-shared")
#: Flags used when the compiler refuses :data:`DEFAULT_FLAGS`.
PORTABLE_FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")

_warned_no_compiler = False
_accepted_flags: dict[tuple[str, tuple[str, ...]], bool] = {}


def cache_dir() -> Path:
    """The directory compiled artifacts are kept in (created on first use)."""
    env = os.environ.get("UAVRIG_CACHE_DIR")
    if env:
        path = Path(env).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
        path = base / "uavrig"
    path.mkdir(parents=True, exist_ok=True)
    return path


def find_compiler() -> str | None:
    """Path of the C compiler to use, or None when there is none (or compilation is disabled)."""
    return _compiler()[0]


def _compiler() -> tuple[str | None, str]:
    """(compiler path or None, why there is none: the text of the note printed then)."""
    if os.environ.get("UAVRIG_NO_COMPILE", "").strip() not in ("", "0"):
        return None, "compilation is off (UAVRIG_NO_COMPILE is set)"
    cc = os.environ.get("CC")
    if cc:
        found = shutil.which(cc)
        return found, "" if found else f"the C compiler CC={cc!r} was not found (fix or unset CC)"
    for name in ("gcc", "cc", "clang"):
        found = shutil.which(name)
        if found:
            return found, ""
    return None, "no C compiler found (none of gcc, cc, clang on PATH; or set CC)"


def _note(message: str) -> None:
    print(f"uavrig: {message}", file=sys.stderr, flush=True)


def generated_source(fn: ca.Function | list[ca.Function]) -> str:
    """The C source CasADi generates for ``fn`` (one file, no main; several functions share one file)."""
    fns = fn if isinstance(fn, list) else [fn]
    with tempfile.TemporaryDirectory(prefix="uavrig-cg-") as tmp:
        name = f"{fns[0].name()}.c"
        cg = ca.CodeGenerator(name, {"with_header": False, "verbose": False})
        for f in fns:
            cg.add(f)
        cg.generate(tmp + os.sep)
        return (Path(tmp) / name).read_text()


def cpu_identity() -> str:
    """What ``-march=native`` compiles for: the machine, the CPU model and its feature flags."""
    parts = [platform.machine()]
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith(("model name", "flags")):
                    parts.append(line.split(":", 1)[1].strip())
                if len(parts) == 3:
                    break
    except OSError:
        parts.append(platform.processor())
    return "|".join(parts)


def build_flags(compiler: str, flags: tuple[str, ...] = DEFAULT_FLAGS) -> tuple[str, ...]:
    """``flags`` if ``compiler`` accepts them (one test compile per process), else :data:`PORTABLE_FLAGS`."""
    key = (compiler, flags)
    if key not in _accepted_flags:
        with tempfile.TemporaryDirectory(prefix="uavrig-flags-") as tmp:
            src = Path(tmp) / "t.c"
            src.write_text("double uavrig_flags_probe(double x) { return 2 * x; }\n")
            try:
                proc = subprocess.run(
                    [compiler, *flags, str(src), "-o", str(Path(tmp) / "t.so")], capture_output=True, timeout=60
                )
                _accepted_flags[key] = proc.returncode == 0
            except (OSError, subprocess.SubprocessError):
                _accepted_flags[key] = False
    return flags if _accepted_flags[key] else PORTABLE_FLAGS


def artifact_key(source: str, compiler: str, flags: tuple[str, ...]) -> str:
    """Hash (16 hex digits) of a generated source with everything else that shapes the binary.

    That is the CasADi version, the compiler, its flags and, for ``-march=native``, the CPU.
    """
    h = hashlib.sha256()
    native = any(f in ("-march=native", "-mtune=native", "-mcpu=native") for f in flags)
    target = cpu_identity() if native else ""
    for part in (source, ca.__version__, compiler, " ".join(flags), target):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def compiled(fn: ca.Function, *, label: str, flags: tuple[str, ...] = DEFAULT_FLAGS) -> tuple[ca.Function, bool]:
    """A compiled equivalent of ``fn`` from the cache (building it on a miss), or ``fn`` itself.

    Args:
        fn: The CasADi function to compile (its name becomes the C symbol).
        label: What it is for, used in the build message (for example ``"NMPC N=30, box"``).
        flags: Compiler flags (replaced by :data:`PORTABLE_FLAGS` when the compiler refuses them).

    Returns:
        (function, is_compiled). ``is_compiled`` is False when no C compiler is available or the
        build failed; the function is then ``fn`` (uncompiled) and a note was printed on stderr.

    """
    fns, ok = compiled_many([fn], label=label, flags=flags)
    return fns[0], ok


def compiled_many(
    fns: list[ca.Function], *, label: str, flags: tuple[str, ...] = DEFAULT_FLAGS
) -> tuple[list[ca.Function], bool]:
    """Compiled equivalents of several functions, built into one shared library (see :func:`compiled`).

    The library is named after the first function; a function called by another is generated once.
    Returns (functions in the order given, is_compiled); uncompiled ``fns`` when nothing could be built.
    """
    loaded, ok, _ = compiled_library(fns, label=label, flags=flags)
    return loaded, ok


def compiled_library(
    fns: list[ca.Function], *, label: str, flags: tuple[str, ...] = DEFAULT_FLAGS
) -> tuple[list[ca.Function], bool, Path | None]:
    """:func:`compiled_many` that also returns the shared library's path (None when uncompiled).

    The library's C symbols are CasADi's generated API (``name(arg, res, iw, w, mem)``,
    ``name_work``, ...), so it can also be called without CasADi (:mod:`uavrig.nmpc.direct`).
    """
    global _warned_no_compiler
    compiler, why = _compiler()
    if compiler is None:
        if not _warned_no_compiler:
            _note(f"{why}: the NMPC runs uncompiled, several times slower")
            _warned_no_compiler = True
        return fns, False, None
    flags = build_flags(compiler, flags)
    source = generated_source(fns)
    key = artifact_key(source, compiler, flags)
    name = fns[0].name()
    try:
        lib = cache_dir() / f"{name}_{key}.so"
    except OSError as exc:
        _note(f"cannot create the cache directory ({exc}); set UAVRIG_CACHE_DIR. Running uncompiled (slower)")
        return fns, False, None
    if lib.exists():
        try:
            return [ca.external(f.name(), str(lib)) for f in fns], True, lib
        except RuntimeError as exc:  # unreadable or foreign library: build it again
            _note(f"cached {lib.name} could not be loaded ({str(exc).strip()[:200]}); rebuilding")
    _note(f"building compiled functions for {label} (one-off, can take a minute) -> {lib}")
    t0 = time.perf_counter()
    try:
        build(source, name, lib, compiler, flags)
        loaded = [ca.external(f.name(), str(lib)) for f in fns]
    except (OSError, RuntimeError, subprocess.CalledProcessError) as exc:
        detail = getattr(exc, "stderr", None) or str(exc)
        _note(f"compiling {label} failed, running uncompiled (slower): {str(detail).strip()[:400]}")
        return fns, False, None
    _note(f"built {lib.name} in {time.perf_counter() - t0:.1f} s")
    return loaded, True, lib


def build(
    source: str, name: str, lib: Path, compiler: str, flags: tuple[str, ...], libs: tuple[str, ...] = ()
) -> None:
    """Compile ``source`` to ``lib`` atomically (concurrent builders never see a half-written file).

    ``libs``: linker arguments placed after the source (libraries and their search paths).
    """
    with tempfile.TemporaryDirectory(prefix="uavrig-build-", dir=lib.parent) as tmp:
        src = Path(tmp) / f"{name}.c"
        src.write_text(source)
        out = Path(tmp) / lib.name
        subprocess.run(
            [compiler, *flags, str(src), "-o", str(out), *libs, "-lm"], check=True, capture_output=True, text=True
        )
        os.replace(out, lib)
