"""One sample of a finished (or running) sweep, as the scenario that reproduces its run.

The sample is made again from the sweep's manifest (the resolved base scenario, the quantities, the
sampling) exactly as the sweep made it, and checked against the row the sweep wrote: the values in
the row must be the values made now, so a scenario that would not reproduce the row is never shown.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uavrig.sweep import store
from uavrig.sweep.spec import Sweep, SweepError


def sweep_from_manifest(manifest: dict[str, Any]) -> Sweep:
    """The sweep as it was run (its base scenario as resolved then, its number of draws)."""
    raw = dict(manifest["sweep_file"])
    raw["scenario"] = manifest["base"]
    raw.pop("set", None)  # already applied to the stored base
    order = list(manifest.get("quantities") or [])
    if isinstance(raw.get("uncertain"), dict) and order:  # file order decides each quantity's coordinate
        raw["uncertain"] = {q: raw["uncertain"][q] for q in order if q in raw["uncertain"]}
    raw.setdefault("sampling", {})
    raw["sampling"] = {**dict(raw["sampling"] or {}), "samples": int(manifest["sweep"]["draws"])}
    return Sweep.from_dict(raw, source=manifest["sweep"].get("source", "<sweep>"),
                           name=manifest["sweep"]["name"])


def sample_yaml_data(folder: str | Path, k: int, controller: str | None = None) -> tuple[dict[str, Any], str]:
    """Sample ``k``'s scenario mapping with ``controller``'s choice (default: the first), and a note.

    Raises:
        SweepError: no such sample or controller, or values that differ from the sweep's row.

    """
    from uavrig.sweep.run import fingerprint, plan

    folder = Path(folder)
    manifest = store.read_manifest(folder)
    if manifest is None:
        raise SweepError(f"{folder}: not a sweep folder (no {store.MANIFEST})")
    sweep = sweep_from_manifest(manifest)
    labels = [c.label for c in sweep.controllers]
    if controller is None:
        controller = labels[0]
    if controller not in labels:
        raise SweepError(f"--controller: the sweep has no controller '{controller}' (it has: {', '.join(labels)})")
    if k >= sweep.n_samples:
        raise SweepError(f"--sample: the sweep has samples 0 to {sweep.n_samples - 1}, got {k}")
    p = plan(sweep, check_controllers=False)
    j = labels.index(controller)
    task = next(t for t in p.tasks if t.sample == k and t.variant == j)
    row = next((r for r in store.read_rows(folder) if r.get("sample") == k and r.get("controller") == controller), None)
    note = ""
    if row is None:
        note = f"sample {k} with {controller} has no row in {folder} yet"
    else:
        made = {f"value.{path}": value for path, value in task.values.items()}
        import json

        for col, value in made.items():
            written = row.get(col)
            value = json.dumps(value) if isinstance(value, (list, dict)) else value
            if written != value:
                raise SweepError(f"sample {k}: {col[len('value.'):]} is {written!r} in the sweep's row but "
                                 f"{value!r} when made again: the sampling code changed; this scenario would not "
                                 "reproduce the row")
    if manifest.get("fingerprint", {}).get("code") != fingerprint(sweep)["code"]:
        note = (note + "; " if note else "") + ("uavrig's code changed since the sweep ran: `uavrig sim` may not "
                                                "reproduce its row bit for bit")
    return dict(task.scenario), note


__all__ = ["sample_yaml_data", "sweep_from_manifest"]
