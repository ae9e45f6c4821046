"""The rig's physics: the Lagrangian equations, the MuJoCo plant, linearization, the hover model with
latency, analysis and the model cross-check (docs/model.md).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".equations": (
        "damping_matrix", "casadi_terms", "terms", "gyroscopic_matrix", "f", "casadi_f", "jacobians", "energy",
        "discrete_model", "casadi_f_loaded", "load_force_matrix"
    ),
    ".plant": (
        "INTEGRATORS", "DEFAULT_TIMESTEP", "DEFAULT_INTEGRATOR", "DivergenceError", "build_spec", "build_model",
        "PlantEvents", "Plant"
    ),
    ".analytic_plant": ("ANALYTIC_INTEGRATORS", "PLANTS", "AnalyticPlant", "make_plant"),
    ".linearize": ("SOURCES", "mujoco_jacobians", "analytic_jacobians", "LinearModel", "output_matrices", "discretize"),
    ".latency": ("LATENCY_KEYS", "LATENCY_MAX", "Latency", "LatencyModel", "latency_model"),
    ".analysis": ("SCHUR_TOL", "Analysis", "analyze", "complex_pairs", "plot_pole_map", "zoom_window",
                  "ZOOM_RADIUS"),
    ".crosscheck": (
        "JACOBIAN_TOL", "FREE_RESPONSE_TOL", "LINEAR_REL_TOL", "FREE_X0", "FREE_DURATION", "LINEAR_PHI0",
        "LINEAR_DURATION", "CheckRow", "CheckReport", "rel_frobenius", "analytic_free_response",
        "mujoco_free_response", "free_sample_period", "free_response_error", "linear_vs_nonlinear", "run_check"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
