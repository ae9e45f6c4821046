"""What a run leaves: the run record, metrics, tables, figures, provenance (what decides a run) and the
comparison of several controllers.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".run": (
        "SERIES_FILE", "METRICS_FILE", "META_FILE", "RunResult", "ARRAY_FIELDS", "SAMPLE_SERIES", "FINE_SERIES",
        "sample_log", "params_from_meta", "WALL_CLOCK_VALUES", "WALL_CLOCK_METRICS", "to_jsonable"
    ),
    ".metrics": (
        "X_MAX", "SETTLE_FRACTION", "FALLBACK_BAND", "AXES", "last_step", "step_metrics", "value_metrics",
        "tracking", "compute"
    ),
    ".tables": (
        "Column", "COLUMNS", "lookup", "value_text", "headers", "cells", "markdown_table", "status",
        "metrics_table", "bounds_text"
    ),
    ".plots": ("DPI", "save_figure", "plot_states", "transient_window", "MOTOR_COLOURS", "plot_inputs"),
    ".provenance": (
        "canonical", "changed_parts", "fingerprint_of_parts", "fingerprint_parts", "controller_code",
        "describe_resolved", "digest", "fingerprint_resolved", "library_versions", "stamp_resolved",
        "scenario_description", "source_digest", "source_files", "code_digest", "code_files", "changed_files",
        "controller_modules", "import_closure", "RUN_MODULES"
    ),
    ".compare": (
        "CompareOutputs", "slug", "expected_meta", "saved_run_matches", "REUSED_NOTE", "run_or_reuse",
        "check_settings", "metrics_markdown", "metrics_json"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
