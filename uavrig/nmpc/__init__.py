"""Nonlinear MPC on the analytic model: the OCP and its solvers, the EKF, the compiled-artifact cache."""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".ocp": (
        "NX", "NV", "INPUT_SETS", "X_MAX", "MAX_HORIZON", "MAX_SUBSTEPS", "Q_THESIS", "R_THESIS", "OCPSettings",
        "QPResult", "SolveResult", "HPIPM_STATUS", "HPIPM_DEFAULTS", "HPIPM_ACCURATE", "qp_status_text",
        "PARAM_NAMES", "NP", "param_vector", "SymbolicParams", "damping", "mixer", "discrete_dynamics",
        "model_jacobian", "stage_function", "OCP"
    ),
    ".ekf": (
        "default_process_noise", "DEFAULT_R", "DEFAULT_Q_DISTURBANCE", "DEFAULT_P0_DISTURBANCE",
        "DEFAULT_Q_LAG", "EKFSettings", "EKF"
    ),
    ".augment": ("NU", "AUX_BOUND", "Latency", "Augmentation", "DISTURBANCE_MODELS", "detectability"),
    ".rti": ("FusedRTI",),
    ".direct": (
        "HPIPM_MODES", "HPIPM_REAL_OPTIONS", "HPIPM_INT_OPTIONS", "HPIPM_OPTIONS", "option_arrays", "SHIM",
        "shim_library", "load_shim", "DirectRTI", "a_map"
    ),
    ".cache": (
        "DEFAULT_FLAGS", "PORTABLE_FLAGS", "cache_dir", "find_compiler", "generated_source", "cpu_identity",
        "build_flags", "artifact_key", "compiled", "compiled_many", "compiled_library", "build"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
