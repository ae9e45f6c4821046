"""The identification data format: a CSV of measured outputs and applied inputs, and the experiment
file (YAML) that says how the rig was set up for it.

CSV (one header line; lines starting with ``#`` are comments):

- ``t`` [s], strictly increasing (uniform or not), required;
- measured outputs ``x``, ``y`` [m], ``theta``, ``phi`` [rad] (any subset; a missing column is not measured);
- the input as ``T``, ``M`` [N, N m], or as motor thrusts ``T_l``, ``T_r`` [N], or as ESC commands
  ``cmd_l``, ``cmd_r`` (converted with a thrust map); no input columns means the motors were off;
- a thrust stand's record: ``command`` (one motor's raw ESC command) and ``thrust_N`` (the scale's
  reading [N]); such a file is also a table :meth:`uavrig.realism.actuators.TableThrustMap.from_csv` reads.

Bad data is refused with the line and the column (:class:`DataError`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uavrig.coords import OUTPUT_NAMES
from uavrig.errors import InputError

#: Columns of the data format, in the order they are written.
INPUT_GROUPS: dict[str, tuple[str, str]] = {"u": ("T", "M"), "motors": ("T_l", "T_r"), "cmd": ("cmd_l", "cmd_r")}
COLUMNS: tuple[str, ...] = ("t", *OUTPUT_NAMES, "T", "M", "T_l", "T_r", "cmd_l", "cmd_r", "command", "thrust_N")
UNITS: dict[str, str] = {
    "t": "s", "x": "m", "y": "m", "theta": "rad", "phi": "rad", "T": "N", "M": "N m", "T_l": "N", "T_r": "N",
    "cmd_l": "ESC command", "cmd_r": "ESC command", "command": "ESC command", "thrust_N": "N",
}
#: Plausibility limits: a value beyond them is a unit mistake (degrees, millimetres), not a measurement.
LIMITS: dict[str, float] = {"theta": 2 * math.pi, "phi": 2 * math.pi, "x": 10.0, "y": 10.0}
LOCKABLE: tuple[str, ...] = OUTPUT_NAMES


class DataError(InputError, ValueError):
    """A data or experiment file is malformed; the message names the file, the line and the column."""


@dataclass
class Dataset:
    """One experiment's samples and set-up.

    Attributes:
        t: Sample times (K,) [s].
        columns: Every other column of the CSV by name, each (K,).
        locked: Locked joints and the value each was held at [m or rad].
        source: Where the data came from (a file name), for messages.
        name: The experiment's name.
        meta: Everything else the experiment file said (settings, truth, seed, sensors).

    """

    t: np.ndarray
    columns: dict[str, np.ndarray]
    locked: dict[str, float] = field(default_factory=dict)
    source: str = "data"
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def outputs(self) -> list[str]:
        """Measured outputs present in the data, in the order x, y, theta, phi."""
        return [n for n in OUTPUT_NAMES if n in self.columns]

    @property
    def is_thrust_stand(self) -> bool:
        """True for a thrust-stand record (columns ``command`` and ``thrust_N``)."""
        return "thrust_N" in self.columns

    @property
    def input_kind(self) -> str | None:
        """Which input columns the data has: ``"u"`` (T, M), ``"motors"`` (T_l, T_r), ``"cmd"`` or None."""
        for kind, (a, _) in INPUT_GROUPS.items():
            if a in self.columns:
                return kind
        return None

    def __len__(self) -> int:
        return len(self.t)


def _where(source: str, line: int, col: str | None = None) -> str:
    return f"{source}: line {line}" + (f", column '{col}'" if col else "")


def read_csv(path: str | Path) -> Dataset:
    """Read and check a data CSV (see the module docstring for the format).

    Raises:
        DataError: the first problem found, with its line and column.

    """
    path = Path(path)
    src = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise DataError(f"{src}: cannot read the data file ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise DataError(f"{src}: not a text file ({exc.reason})") from exc
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines())) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise DataError(f"{src}: empty file (expected a header line such as 't,phi')")
    header_line, header = rows[0]
    names = [h.strip() for h in header]
    for j, n in enumerate(names):
        if n not in COLUMNS:
            raise DataError(f"{_where(src, header_line, n)}: unknown column (known: {', '.join(COLUMNS)})")
        if n in names[:j]:
            raise DataError(f"{_where(src, header_line, n)}: column given twice")
    if "t" not in names:
        raise DataError(f"{src}: line {header_line}: no column 't' (the sample times in s)")
    present = [k for k, (a, b) in INPUT_GROUPS.items() if a in names or b in names]
    for k in present:
        a, b = INPUT_GROUPS[k]
        if not (a in names and b in names):
            have, miss = (a, b) if a in names else (b, a)
            raise DataError(f"{_where(src, header_line, have)}: the input column '{have}' needs '{miss}' too")
    stand = [n for n in ("command", "thrust_N") if n in names]
    if len(stand) == 1:
        miss = "thrust_N" if stand[0] == "command" else "command"
        raise DataError(f"{_where(src, header_line, stand[0])}: a thrust-stand record needs '{miss}' too")
    if len(present) > 1:
        groups = " and ".join("/".join(INPUT_GROUPS[k]) for k in present)
        raise DataError(f"{src}: line {header_line}: two inputs given ({groups}): keep one")
    data = np.empty((len(rows) - 1, len(names)))
    for i, (line, row) in enumerate(rows[1:]):
        if len(row) != len(names):
            raise DataError(f"{_where(src, line)}: {len(row)} fields, the header has {len(names)}")
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"{_where(src, line, names[j])}: not a number: {cell.strip()!r}") from None
            if not math.isfinite(v):
                raise DataError(f"{_where(src, line, names[j])}: {cell.strip()} (NaN or infinite values are refused)")
            lim = LIMITS.get(names[j])
            if lim is not None and abs(v) > lim:
                unit = UNITS[names[j]]
                hint = "degrees instead of radians?" if unit == "rad" else "millimetres instead of metres?"
                raise DataError(f"{_where(src, line, names[j])}: |{names[j]}| = {abs(v):g} {unit} > {lim:.4g} "
                                f"{unit}: {hint}")
            data[i, j] = v
    if len(data) < 2:
        raise DataError(f"{src}: {len(data)} data line(s); at least 2 samples are needed")
    t = data[:, names.index("t")]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        line, prev = rows[1 + k][0], rows[k][0]
        what = "repeats" if dt[k - 1] == 0 else "is before"
        raise DataError(f"{_where(src, line, 't')}: t = {t[k]:g} s {what} t = {t[k - 1]:g} s of line {prev} "
                        "(t must be strictly increasing)")
    cols = {n: data[:, j].copy() for j, n in enumerate(names) if n != "t"}
    return Dataset(t=t.copy(), columns=cols, source=src, name=path.stem, meta=header_notes(text, src))


#: The comment lines ``uavrig experiment`` writes at the top of its CSV (read back by :func:`header_notes`).
EXPERIMENT_NOTE = "uavrig experiment "
LOCKED_NOTE = "locked:"


def header_notes(text: str, source: str) -> dict[str, Any]:
    """What a CSV's comment lines say about its experiment: ``experiment`` (the name after
    ``# uavrig experiment``) and ``locked`` ({joint: value}, from ``# locked: x=0, theta=0.32`` or
    ``# locked: none``), each only when the file says it.
    """
    out: dict[str, Any] = {}
    for line in text.splitlines():
        s = line.strip()
        if not s.startswith("#"):
            continue
        note = s[1:].strip()
        if note.startswith(EXPERIMENT_NOTE):
            words = note[len(EXPERIMENT_NOTE):].split()
            out["experiment"] = words[0] if words else ""
        elif note.startswith(LOCKED_NOTE):
            value = note[len(LOCKED_NOTE):].strip()
            out["locked"] = {} if value in ("", "none") else parse_locked(value, f"{source}: '# {LOCKED_NOTE}' line")
    return out


def locked_note(locked: Mapping[str, float]) -> str:
    """The ``locked: ...`` comment (without ``# ``) for these locked joints."""
    return LOCKED_NOTE + " " + (", ".join(f"{k}={float(v):.10g}" for k, v in locked.items()) or "none")


def write_csv(path: str | Path, t: np.ndarray, columns: Mapping[str, np.ndarray], *,
              comments: Sequence[str] = ()) -> None:
    """Write a data CSV atomically (a temporary name, renamed when complete)."""
    path = Path(path)
    names = ["t", *[c for c in COLUMNS if c in columns and c != "t"]]
    unknown = sorted(set(columns) - set(COLUMNS))
    if unknown:
        raise ValueError(f"unknown column(s) {unknown}")
    arr = np.column_stack([np.asarray(t, float), *[np.asarray(columns[n], float) for n in names[1:]]])
    lines = [f"# {c}" for c in comments] + [",".join(names)]
    lines += [",".join(f"{v:.10g}" for v in row) for row in arr]
    _atomic_write_text(path, "\n".join(lines) + "\n")


def _atomic_write_text(path: Path, text: str) -> None:
    from uavrig.files import atomic_write_text

    atomic_write_text(path, text)


def parse_locked(value: Any, source: str) -> dict[str, float]:
    """Locked joints from a list of names (each held at 0) or a mapping name -> value [m or rad].

    Also accepts the command-line text ``"x,y,theta"`` or ``"x=0,theta=0.32"``.
    """
    if value is None:
        return {}
    if isinstance(value, str):
        items: dict[str, Any] = {}
        for part in [p.strip() for p in value.split(",") if p.strip()]:
            name, eq, v = part.partition("=")
            items[name.strip()] = v if eq else 0.0
        value = items
    if isinstance(value, (list, tuple)):
        value = dict.fromkeys(value, 0.0)
    if not isinstance(value, Mapping):
        raise DataError(f"{source}: expected a list of joints or a mapping joint -> value, got {value!r}")
    out: dict[str, float] = {}
    for name, v in value.items():
        if name not in LOCKABLE:
            raise DataError(f"{source}: unknown joint {name!r} (joints: {', '.join(LOCKABLE)})")
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise DataError(f"{source}: {name}: expected a number [m or rad], got {v!r}") from None
        if isinstance(v, bool) or not math.isfinite(fv):
            raise DataError(f"{source}: {name}: expected a finite number [m or rad], got {v!r}")
        out[str(name)] = fv
    if len(out) == len(LOCKABLE):
        raise DataError(f"{source}: every joint is locked; nothing can move")
    return out


EXPERIMENT_KEYS = ("name", "data", "locked", "input", "description", "settings", "truth", "seed", "sensors",
                   "params")


def load_experiment(path: str | Path) -> list[Dataset]:
    """Read an experiment file (YAML) and the data files it names; one :class:`Dataset` per file.

    Keys: ``data`` (a file name or a list, relative to the YAML), ``locked`` (list or mapping),
    ``input`` (a constant ``{T, M}`` when the CSV has no input columns), and free ``name``,
    ``description``, ``settings``, ``truth``, ``seed``, ``sensors``, ``params``.
    """
    path = Path(path)
    src = str(path)
    from uavrig.validate import read_yaml

    doc = read_yaml(path, what="the experiment", error=DataError, source=src)
    from uavrig.validate import Checker, Number

    c = Checker(src)
    doc = c.mapping(doc, "", required=("data",), optional=[k for k in EXPERIMENT_KEYS if k != "data"])
    c.raise_if_any(DataError)
    files = doc["data"]
    if isinstance(files, str):
        files = [files]
    if not files or not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise DataError(f"{src}: data: expected a data file name or a list of them")
    locked = parse_locked(doc.get("locked"), f"{src}: locked")
    const_input = doc.get("input")
    if const_input is not None:
        const_input = c.mapping(const_input, "input", optional=("T", "M"))
        for k in list(const_input):
            const_input[k] = c.get(const_input, k, "input", Number(what="N or N m"))
        c.raise_if_any(DataError)
    meta = {k: doc[k] for k in ("description", "settings", "truth", "seed", "sensors", "params") if k in doc}
    out = []
    for f in files:
        ds = read_csv(path.parent / f)
        if const_input is not None:
            if ds.input_kind is not None:
                raise DataError(f"{src}: input: {f} has input columns already; give one or the other")
            ds.columns["T"] = np.full(len(ds), float(const_input.get("T", 0.0)))
            ds.columns["M"] = np.full(len(ds), float(const_input.get("M", 0.0)))
        ds.locked = dict(locked)
        ds.name = str(doc.get("name", ds.name))
        ds.meta = meta
        out.append(ds)
    return out


def write_experiment(path: str | Path, doc: Mapping[str, Any]) -> None:
    """Write an experiment file (YAML) atomically."""
    _atomic_write_text(Path(path), yaml.safe_dump(dict(doc), sort_keys=False))
