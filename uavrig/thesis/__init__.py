"""The thesis reproduced: its design model, its loop and its reported numbers, side by side with ours
(docs/thesis.md).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".printed": ("APPENDIX_B", "LQR_POLES", "PLACE_POLES", "decimals", "parse_pole", "round_to"),
    ".config": ("MODELS", "THESIS_LOOP", "SCENARIOS", "model_params", "scenario"),
    ".designs": ("design_model", "build", "match_printed", "format_pole"),
    ".table": ("ROW_KEYS", "STATUSES", "RUNS", "build_rows", "run_all", "format_table"),
    ".figures": ("FIGURES", "write_figures"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
