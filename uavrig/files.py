"""Writing outputs safely: checks before any work, atomic writes, and a lock for an output folder.

Every file uavrig writes (figures, videos, images, JSON, markdown, saved runs) goes through this module:

* :func:`check_writable` checks an output path *before* any long work: its folder exists or can be
  made, a file can be created there, and the file name's extension is one that the writer supports.
  A bad path fails at once with one line (:class:`OutputPathError`) naming the path and why.
* :func:`atomic_file` / :func:`atomic_write_text` / :func:`atomic_write_bytes` write under a temporary
  name in the same folder and rename it to the final name only when the writer succeeded; on any
  failure, Ctrl-C included, the temporary file is removed and nothing appears under the final name
  (an existing file of that name is left as it was).
* :func:`atomic_folder` does the same for a folder of several files (a saved run): they are written
  into a temporary folder first and moved into place when all are complete, the file that marks the
  folder as complete (``last``) moved last.
* :func:`folder_lock` keeps two uavrig processes from writing into one output folder at once: the
  second is refused with a message naming the holder's pid (or waits, with ``wait``). The lock is an
  OS file lock (``fcntl.flock``), so the lock of a process that died is free again at once.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path

from uavrig.errors import OutputError

#: File name extensions each kind of output accepts (None: any).
KIND_EXTENSIONS: dict[str, tuple[str, ...] | None] = {
    # what Matplotlib's Agg, PDF, PS and SVG backends write
    "figure": (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps", ".ps"),
    # what PIL writes from an RGB frame
    "image": (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp"),
    "video": (".mp4", ".m4v", ".mov", ".mkv"),  # H.264 in the containers ffmpeg picks by extension
    "json": (".json",),
    "markdown": (".md",),
    "xml": (".xml",),
    "file": None,
}

#: Name of the lock file that :func:`folder_lock` keeps in a locked folder (removed on release).
LOCK_NAME = ".uavrig.lock"

_TMP_MARK = ".tmp-"


class OutputPathError(OutputError, RuntimeError):
    """An output path cannot be written (the message names the path and why)."""


class OutputLockError(OutputPathError):
    """An output folder is in use by another running uavrig process (the message names its pid)."""


#: Where outputs go when no path is given (``out/<scenario>-<controller>-<preset>``, ``out/demo``, ...).
DEFAULT_OUT = Path("out")
#: The characters a generated file or folder name keeps; every other run of characters becomes "-".
NAME_CHARACTERS = "A-Za-z0-9_.=+-"


def slug(text: object, *, empty: str = "run") -> str:
    """A file-name-safe form of a name (scenario, controller, preset, settings): the one rule for
    every generated file and folder name (``empty`` when nothing is left).
    """
    return re.sub(f"[^{NAME_CHARACTERS}]+", "-", str(text)).strip("-") or empty


def _kinds(kinds: str | Sequence[str]) -> tuple[str, ...]:
    out = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    unknown = [k for k in out if k not in KIND_EXTENSIONS and k != "folder"]
    if unknown or not out:
        raise ValueError(f"unknown output kind(s) {unknown or out!r}; known: {sorted(KIND_EXTENSIONS)} and 'folder'")
    return out


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _probe_folder(folder: Path, what: str, shown: Path) -> None:
    """Create ``folder`` (and its parents) and check that a file can be created in it."""
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"cannot write the {what} {shown}: {folder} is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = _mkstemp(folder, ".uavrig-probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputPathError(f"cannot write the {what} {shown}: {_why(exc)}") from exc


def check_writable(
    path: str | os.PathLike[str], *, kinds: str | Sequence[str] = "file", what: str | None = None
) -> Path:
    """Check before any work that the output ``path`` can be written; returns it as a Path.

    The folder that will hold it is created if needed (as writing would), a probe file is created and
    removed there, and the extension is checked against the writers of ``kinds``.

    Args:
        path: The output file, or the output folder for ``kinds="folder"``.
        kinds: One kind or several of :data:`KIND_EXTENSIONS` ("figure", "image", "video", "json",
            "markdown", "xml", "file"), or "folder" (a folder of outputs, e.g. a saved run).
        what: How the message names the output (default: the first kind, e.g. "figure").

    Raises:
        OutputPathError: one line naming the path and what is wrong (unsupported extension, a folder
            where a file is wanted or the reverse, a folder that cannot be made or written).

    """
    ks = _kinds(kinds)
    what = what or ("output folder" if ks == ("folder",) else ks[0])
    p = Path(path)
    if str(path) == "":
        raise OutputPathError(f"cannot write the {what}: the path is empty")
    if "folder" in ks:
        if p.exists() and not p.is_dir():
            raise OutputPathError(f"cannot use {p} as the {what}: it exists and is not a folder")
        _probe_folder(p, what, p)
        return p
    allowed: list[str] = []
    for k in ks:
        ext = KIND_EXTENSIONS[k]
        if ext is None:
            allowed = []
            break
        allowed.extend(ext)
    if p.is_dir():
        raise OutputPathError(f"cannot write the {what} {p}: it is a folder (give a file name)")
    if allowed and p.suffix.lower() not in allowed:
        got = f"'{p.suffix}'" if p.suffix else "no extension"
        raise OutputPathError(f"cannot write the {what} {p}: {got} is not a supported file type "
                              f"(use {', '.join(dict.fromkeys(allowed))})")
    _probe_folder(p.parent, what, p)
    return p


def writable_output(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` as a Path after creating its folder and checking that a file can be written there.

    The check of :func:`check_writable` for a file of any type, the message naming it ``what``.

    Raises:
        OutputPathError: the folder cannot be created or the file cannot be written (names the path and why).

    """
    kind = what if what in KIND_EXTENSIONS else "file"
    return check_writable(path, kinds=kind, what=what)


# -- atomic files ------------------------------------------------------------------------------------
def _mkstemp(folder: Path, stem: str, suffix: str = "") -> tuple[int, Path]:
    for _ in range(100):
        cand = folder / f"{stem}{_TMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}{suffix}"
        try:
            return os.open(cand, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644), cand
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(folder))


def temp_name(path: str | os.PathLike[str]) -> Path:
    """A fresh temporary name next to ``path`` that keeps its extension (writers pick the format by it):
    ``dir/.name.tmp-<pid>-<random>.ext``. The name is not created.
    """
    p = Path(path)
    return p.parent / f".{p.stem}{_TMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}{p.suffix}"


def is_temp_name(path: str | os.PathLike[str]) -> bool:
    """True for a name made by :func:`temp_name` (or by :func:`atomic_folder`)."""
    name = Path(path).name
    return name.startswith(".") and _TMP_MARK in name


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Write a file under a temporary name and rename it to ``path`` when the block succeeds.

    Yields the temporary path (same folder, same extension); the block writes it in any way
    (``fig.savefig(tmp)``, an encoder, ...). On success it is renamed over ``path`` (an atomic
    replace on POSIX and Windows); on any exception, KeyboardInterrupt included, it is removed and
    ``path`` is untouched. The folder is created if needed.

    Raises:
        OutputPathError: the block finished without writing the temporary file.

    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(final)
    try:
        yield tmp
        if not tmp.exists():
            raise OutputPathError(f"writing {final} produced no file")
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            if tmp.is_dir():
                shutil.rmtree(tmp)
            else:
                tmp.unlink()
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_file`); returns the path."""
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_file`); returns the path."""
    return atomic_write_bytes(path, text.encode(encoding))


# -- atomic folders ----------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str], *, last: str | None = None) -> Iterator[Path]:
    """Write a folder of files under a temporary name and move them into ``path`` when all are written.

    Yields a fresh temporary folder next to ``path``. When the block succeeds:

    * if ``path`` does not exist, the temporary folder is renamed to it (one atomic step);
    * otherwise its files replace those of the same name in ``path`` one by one (other files there are
      kept). ``last`` names the file that marks the folder as complete (a run's ``meta.json``): it is
      removed from ``path`` first and moved in last, so that a reader never sees it beside a mix of
      old and new files.

    On any exception, KeyboardInterrupt included, the temporary folder is removed and ``path`` is left
    as it was.
    """
    final = Path(path)
    if final.exists() and not final.is_dir():
        raise OutputPathError(f"cannot write the folder {final}: it exists and is not a folder")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(final.parent / (final.name + ".d"))
    tmp.mkdir()
    try:
        yield tmp
        if not final.exists():
            try:
                os.rename(tmp, final)
                return
            except OSError:  # created meanwhile (or a file system without directory renames): merge below
                final.mkdir(parents=True, exist_ok=True)
        names = sorted(e.name for e in tmp.iterdir())
        if last is not None and last in names:
            (final / last).unlink(missing_ok=True)
            names.remove(last)
            names.append(last)
        for name in names:
            src, dst = tmp / name, final / name
            if src.is_dir():
                if dst.is_dir():
                    shutil.rmtree(dst)
                os.replace(src, dst)
            else:
                os.replace(src, dst)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# -- the folder lock ---------------------------------------------------------------------------------
_held: dict[str, int] = {}
_held_guard = threading.Lock()


def _holder(lock_file: Path) -> str:
    try:
        text = lock_file.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return "pid unknown"
    pid = text.split()[0] if text else ""
    return f"pid {pid}" if pid.isdigit() else "pid unknown"


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike[str], *, wait: float = 0.0, what: str = "output folder") -> Iterator[Path]:
    """Hold the lock of an output folder for the block (the folder is created if needed).

    A second process asking for the same folder is refused (:class:`OutputLockError`, naming the
    holder's pid), or, with ``wait`` > 0, waits up to ``wait`` seconds for it. The lock file
    ``<folder>/.uavrig.lock`` holds the pid; it is an OS lock (``fcntl.flock``), so a holder that died
    (killed, crashed) leaves nothing that blocks: its lock is taken over at once. Within one process
    the lock is re-entrant (a comparison that locks its folder may save runs that lock it again).
    A folder created here that is still empty at the end is removed again. On platforms without
    ``fcntl`` (Windows) the block runs without a lock.

    Raises:
        OutputLockError: the folder is locked by another process (after ``wait`` seconds).
        OutputPathError: the folder cannot be created.

    """
    root = Path(folder)
    created = not root.exists()
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"cannot create the {what} {root}: {_why(exc)}") from exc
    key = str(root.resolve())
    with _held_guard:
        if key in _held:
            _held[key] += 1
            reentered = True
        else:
            reentered = False
    if reentered:
        try:
            yield root
        finally:
            with _held_guard:
                _held[key] -= 1
        return
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield root
        return

    lock_file = root / LOCK_NAME
    deadline = time.monotonic() + max(wait, 0.0)
    while True:
        fd = os.open(lock_file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EAGAIN, errno.EACCES):
                raise OutputPathError(f"cannot lock the {what} {root}: {_why(exc)}") from exc
            if time.monotonic() >= deadline:
                raise OutputLockError(
                    f"the {what} {root} is in use by another uavrig process ({_holder(lock_file)}); "
                    f"wait for it to finish or choose another folder"
                ) from None
            time.sleep(0.1)
            continue
        # the holder may have removed the file between our open and our lock: then lock the new one
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock_file))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        with _held_guard:
            _held[key] = 1
        yield root
    finally:
        with _held_guard:
            _held.pop(key, None)
        with contextlib.suppress(OSError):
            os.unlink(lock_file)
        os.close(fd)  # closing releases the flock
        if created:  # made for this block and nothing was written (e.g. the run failed): leave no trace
            with contextlib.suppress(OSError):
                root.rmdir()


__all__ = [
    "KIND_EXTENSIONS",
    "OutputLockError",
    "OutputPathError",
    "atomic_file",
    "atomic_folder",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_writable",
    "folder_lock",
    "temp_name",
    "writable_output",
]
