"""Tuning a controller against a sweep: an Optuna study whose trials are sweeps (``uavrig tune``, docs/tune.md).

A trial is one design (the controller's settings, searched over the tune file's space) run on the
tune's samples through the sweep engine; its objective is a statistic of the worst cases (such as
``cvar90(settling_time)``) under constraints (``success_rate >= 0.95``); the winner is written as a
settings file (``best.yaml``) and checked on held-out samples.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".spec": ("Tune", "TuneError", "load_tune", "builtin_tunes", "trial_settings", "pair_poles"),
    ".study": ("run_tune", "TuneOutcome", "TuneInterruptedError", "evaluate", "best_trial", "counts"),
    ".report": ("make_report", "summarize", "TuneReportError"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
