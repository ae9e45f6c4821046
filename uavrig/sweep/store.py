"""A sweep's folder: the manifest, the rows as they arrive, and the final table.

* ``sweep.json``: what the sweep is (the resolved file, its fingerprint and the code's), written
  atomically before the first run.
* ``rows.jsonl``: one JSON line per finished run, appended in one ``write`` per chunk of runs and
  flushed to disk before the next chunk is counted as done. A crash or Ctrl-C can leave at most a torn
  last line, which readers skip and ``--resume`` cuts off before appending: nothing finished is lost,
  nothing is counted twice.
* ``results.parquet`` and ``results.csv``: the table built from the rows (atomically) when the sweep
  is complete or a report is made; pandas reads either (``pandas.read_parquet``, ``pandas.read_csv``),
  and ``pandas.read_json(path, lines=True)`` reads ``rows.jsonl`` itself at any time.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

MANIFEST = "sweep.json"
ROWS = "rows.jsonl"
TABLE_PARQUET = "results.parquet"
TABLE_CSV = "results.csv"
FORMAT = 1


def manifest_path(folder: str | Path) -> Path:
    """The manifest of the sweep in ``folder``."""
    return Path(folder) / MANIFEST


def rows_path(folder: str | Path) -> Path:
    """The row log of the sweep in ``folder``."""
    return Path(folder) / ROWS


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest, or None when ``folder`` holds no sweep."""
    p = manifest_path(folder)
    if not p.exists():
        return None
    return json.loads(p.read_text())


def write_manifest(folder: str | Path, manifest: Mapping[str, Any]) -> None:
    """Write the manifest atomically."""
    from uavrig.files import atomic_write_text

    # key order kept: the order of the uncertain quantities decides which coordinate each one takes
    atomic_write_text(manifest_path(folder), json.dumps(manifest, indent=2) + "\n")


def _good_lines(data: bytes) -> tuple[list[dict[str, Any]], int]:
    """The rows of a log and the byte length of its complete part (a torn last line is not counted)."""
    rows: list[dict[str, Any]] = []
    good = 0
    pos = 0
    while pos < len(data):
        end = data.find(b"\n", pos)
        if end < 0:
            break  # a torn last line (the writer stopped mid-write)
        line = data[pos:end]
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                break
        pos = end + 1
        good = pos
    return rows, good


def read_rows(folder: str | Path) -> list[dict[str, Any]]:
    """Every complete row in the sweep's log (a torn last line is skipped)."""
    p = rows_path(folder)
    if not p.exists():
        return []
    rows, _ = _good_lines(p.read_bytes())
    return rows


def repair(folder: str | Path) -> int:
    """Cut a torn last line off the log (before appending to it); returns the number of bytes removed."""
    p = rows_path(folder)
    if not p.exists():
        return 0
    data = p.read_bytes()
    _, good = _good_lines(data)
    if good < len(data):
        with open(p, "r+b") as f:
            f.truncate(good)
            f.flush()
            os.fsync(f.fileno())
    return len(data) - good


class RowWriter:
    """Appends rows to the log: one ``write`` per batch, flushed and synced before it returns."""

    def __init__(self, folder: str | Path) -> None:
        self.path = rows_path(folder)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def write(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Append the rows (all of them or, after a crash, a torn line that readers skip)."""
        data = b"".join(json.dumps(dict(r), sort_keys=True, allow_nan=False, default=_jsonable).encode() + b"\n"
                        for r in rows)
        if not data:
            return
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view)
            view = view[n:]
        os.fsync(self.fd)

    def close(self) -> None:
        """Close the log."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def __enter__(self) -> RowWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _jsonable(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-able: {type(value).__name__}")


def dataframe(rows: list[dict[str, Any]]) -> Any:
    """The rows as a pandas DataFrame, sorted by (sample, variant), columns in a stable order."""
    import pandas as pd

    df = pd.DataFrame(rows)
    if df.empty:
        return df
    first = [c for c in ("sample", "controller", "controller_name", "variant", "preset", "settings", "seed",
                         "status", "reason") if c in df.columns]
    values = sorted(c for c in df.columns if c.startswith("value."))
    rest = sorted(c for c in df.columns if c not in first and c not in values)
    return df[first + values + rest].sort_values(["sample", "variant"], kind="stable").reset_index(drop=True)


def write_table(folder: str | Path, rows: list[dict[str, Any]]) -> list[Path]:
    """Write ``results.parquet`` (with pyarrow) and ``results.csv`` atomically; returns the paths written."""
    from uavrig.files import atomic_file

    df = dataframe(rows)
    out: list[Path] = []
    folder = Path(folder)
    with atomic_file(folder / TABLE_CSV) as tmp:
        df.to_csv(tmp, index=False)
    out.append(folder / TABLE_CSV)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return out
    with atomic_file(folder / TABLE_PARQUET) as tmp:
        df.to_parquet(tmp, index=False)
    out.append(folder / TABLE_PARQUET)
    return out


def load_table(spec: str | Path) -> Any:
    """A sweep's results as a DataFrame from its folder, its ``rows.jsonl``, ``results.parquet`` or ``results.csv``."""
    import pandas as pd

    p = Path(spec)
    if p.is_dir():
        return dataframe(read_rows(p))
    if p.name.endswith(".jsonl"):
        return dataframe(_good_lines(p.read_bytes())[0])
    if p.suffix == ".parquet":
        return pd.read_parquet(p)
    return pd.read_csv(p)


__all__ = ["read_manifest", "write_manifest", "read_rows", "repair", "RowWriter", "dataframe", "write_table",
           "load_table", "MANIFEST", "ROWS", "TABLE_PARQUET", "TABLE_CSV"]
