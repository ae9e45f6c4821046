"""The report of a tune: the winner, its held-out check, the trial counts, the Pareto front, the figures.

JSON keys (``uavrig tune report DIR --json``): ``best`` {``trial``, ``settings``, ``objective``,
``success_rate``, ``feasible``, ``terms``}, ``heldout`` {``objective``, ``success_rate``, ``samples``,
``controllers``} (null before the held-out run), ``trials`` {``complete``, ``pruned``, ``failed``,
``interrupted``, ``running``, ``waiting``}, ``pareto`` (several objectives: the front's trials with
their ``values``; else null), ``tune``, ``files``. Figures (Optuna's ``optuna.visualization.matplotlib``):
``history.png`` (the objective over the trials), ``importances.png`` (each parameter's importance,
fANOVA), ``pareto.png`` (several objectives).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from uavrig.errors import InputError
from uavrig.tune.study import (
    HELDOUT_DIR,
    TUNED_LABEL,
    best_trial,
    constraint_values,
    counts,
    feasible,
    heldout_summary,
    open_study,
    pareto_trials,
    read_manifest,
    sweep_duration,
)


class TuneReportError(InputError, ValueError):
    """The folder holds no tune (one line)."""


def _tune_of(folder: Path) -> Any:
    """The tune of the folder, rebuilt from the file as read (kept in the manifest)."""
    from uavrig.tune.spec import Tune, TuneError

    manifest = read_manifest(folder)
    if manifest is None:
        raise TuneReportError(f"{folder}: not a tune folder (no tune.json); give the --out of `uavrig tune`")
    src = manifest["tune"].get("source", "<tune>")
    try:
        base = Path(src).parent if src and not src.startswith("<") else Path.cwd()
        return Tune.from_dict(manifest["tune_file"], source=src, name=manifest["study"], folder=base), manifest
    except TuneError as exc:
        raise TuneReportError(f"{folder}: the tune file kept in tune.json no longer reads: {exc}") from exc


def summarize(folder: str | Path, *, storage: str | None = None) -> dict[str, Any]:
    """The report's data (see the module docstring); JSON-compatible."""
    folder = Path(folder)
    tune, manifest = _tune_of(folder)
    study = open_study(tune, folder, storage or manifest.get("storage"), create=False)
    best = best_trial(study, tune)
    out: dict[str, Any] = {"tune": manifest["tune"], "trials": counts(study), "best": None, "heldout": None,
                           "pareto": None}
    if best is not None:
        out["best"] = {"trial": int(best.number), "settings": best.user_attrs.get("settings", {}),
                       "objective": list(best.values) if tune.multi else best.value,
                       "success_rate": best.user_attrs.get("success_rate"),
                       "feasible": feasible(best), "constraints": constraint_values(best),
                       "terms": best.user_attrs.get("terms", {}), "params": dict(best.params)}
        held = folder / HELDOUT_DIR / f"trial-{best.number:04d}"
        if (held / "sweep.json").exists():
            out["heldout"] = heldout_summary(tune, held, sweep_duration(tune.sweep), best.number)
    if tune.multi:
        out["pareto"] = [{"trial": int(t.number), "values": list(t.values),
                          "success_rate": t.user_attrs.get("success_rate"), "params": dict(t.params)}
                         for t in pareto_trials(study, tune)]
    return out


def figures(folder: str | Path, *, storage: str | None = None) -> tuple[list[Path], list[str]]:
    """``history.png``, ``importances.png`` and (several objectives) ``pareto.png`` with Optuna's matplotlib
    plots; returns the files written and why any figure was left out.
    """
    import matplotlib

    matplotlib.use("Agg")
    import optuna.visualization.matplotlib as vm
    from matplotlib import pyplot as plt
    from optuna.trial import TrialState

    from uavrig.files import atomic_file

    folder = Path(folder)
    tune, manifest = _tune_of(folder)
    study = open_study(tune, folder, storage or manifest.get("storage"), create=False)
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    target = (lambda t: t.values[0]) if tune.multi else None
    name = objective_text(tune.objectives[0])
    plots: list[tuple[str, Any]] = [
        ("history.png", lambda: vm.plot_optimization_history(study, target=target, target_name=name)),
    ]
    if len(complete) >= 2 and tune.params:
        plots.append(("importances.png", lambda: vm.plot_param_importances(study, target=target, target_name=name)))
    if tune.multi and len(tune.objectives) in (2, 3):
        plots.append(("pareto.png", lambda: vm.plot_pareto_front(study)))
    written: list[Path] = []
    skipped: list[str] = []
    for file, make in plots:
        try:
            ax = make()
        except (ValueError, RuntimeError, ZeroDivisionError) as exc:
            skipped.append(f"{file}: {exc}")
            continue
        fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
        fig.set_size_inches(10, 5)
        fig.tight_layout()
        with atomic_file(folder / file) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
        plt.close(fig)
        written.append(folder / file)
    if not tune.multi and len(complete) < 2:
        skipped.append("importances.png: fewer than two complete trials")
    return written, skipped


def make_report(folder: str | Path, *, with_figures: bool = True, storage: str | None = None) -> dict[str, Any]:
    """The report (:func:`summarize`), written as ``DIR/report.json`` and ``DIR/report.md``, with the figures."""
    from uavrig.files import atomic_write_text

    folder = Path(folder)
    data = summarize(folder, storage=storage)
    files: list[Path] = []
    if with_figures:
        files, skipped = figures(folder, storage=storage)
        data["figures_skipped"] = skipped
    data["files"] = [str(p) for p in files]
    atomic_write_text(folder / "report.json", json.dumps(data, indent=2, default=str) + "\n")
    atomic_write_text(folder / "report.md", markdown(data))
    data["files"] += [str(folder / "report.json"), str(folder / "report.md")]
    return data


def objective_text(terms: Any) -> str:
    """``"cvar90(settling_time) + 2 cvar90(max_abs_phi)"``: an objective's terms with their weights."""
    return " + ".join(t.text if t.weight == 1 else f"{t.weight:g} {t.text}" for t in terms)


def _num(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return ", ".join(_num(y) for y in x)
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def markdown(data: dict[str, Any]) -> str:
    """The report as Markdown (what ``uavrig tune report`` prints)."""
    t = data["trials"]
    tune = data["tune"]
    lines = [f"tune {tune['name']}: {tune['controller']}"
             + (f"/{tune['preset']}" if tune.get("preset") else "")
             + f" on {tune['samples']} samples of {tune['sweep']}", "",
             f"trials: {t['complete']} complete, {t['pruned']} pruned, {t['failed']} failed"
             + (f", {t['interrupted']} interrupted (run again)" if t.get("interrupted") else ""), ""]
    b = data.get("best")
    if b is None:
        lines.append("no trial has completed yet")
    else:
        lines += [f"best: trial {b['trial']}, objective {_num(b['objective'])}, success rate "
                  f"{_num(b['success_rate'])}" + ("" if b["feasible"] else " (constraints not met)"), ""]
        lines += ["| parameter | value |", "|---|---|"]
        lines += [f"| {k} | {_num(x)} |" for k, x in b.get("params", {}).items()]
    h = data.get("heldout")
    if h:
        lines += ["", f"held-out samples ({h['samples']}, seed {h['seed']}):", "",
                  "| design | success | objective | CVaR90 settling [s] (a failure: never settled) | "
                  "CVaR90 max abs phi [rad] | CVaR90 peak T [N] |", "|---|---|---|---|---|---|"]
        for label, e in h["controllers"].items():
            m = e["metrics"]
            name = f"{label} (trial {h['trial']})" if label == TUNED_LABEL else label
            lines.append(f"| {name} | {e['success_rate']:.1%} | {_num(e['objective'])} | "
                         f"{_num(e.get('settling_time_cvar90'))} | {_num(m.get('max_abs_phi'))} | "
                         f"{_num(m.get('peak_T'))} |")
    if data.get("pareto"):
        lines += ["", "Pareto front:", "", "| trial | objectives | success |", "|---|---|---|"]
        lines += [f"| {p['trial']} | {_num(p['values'])} | {_num(p['success_rate'])} |" for p in data["pareto"]]
    return "\n".join(lines) + "\n"


__all__ = ["summarize", "figures", "make_report", "markdown", "TuneReportError"]
