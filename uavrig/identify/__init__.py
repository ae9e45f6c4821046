"""Grey-box identification of the rig (thesis sec. 2.6), and a virtual lab to try it on.

- :mod:`uavrig.identify.data`: the data format (CSV + experiment YAML) and its checks;
- :mod:`uavrig.identify.lab`: the built-in experiments on the MuJoCo plant with joints locked;
- :mod:`uavrig.identify.simulate`: the analytic model with joints locked, with sensitivities;
- :mod:`uavrig.identify.fit`: the output-error fit with standard errors, intervals, correlations;
- :mod:`uavrig.identify.closed_forms`: the thesis's quick methods (decay fit, force balance, quadratic).

Heavy modules (MuJoCo, CasADi) load only when the submodule that needs them is imported.
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".data": (
        "INPUT_GROUPS", "COLUMNS", "UNITS", "LIMITS", "LOCKABLE", "DataError", "Dataset", "read_csv",
        "EXPERIMENT_NOTE", "LOCKED_NOTE", "header_notes", "locked_note", "write_csv", "parse_locked",
        "EXPERIMENT_KEYS", "load_experiment", "write_experiment"
    ),
    ".lab": (
        "LAB_NOISE", "LabError", "Experiment", "EXPERIMENTS", "SENSOR_SETTINGS", "SETTING_UNITS",
        "EXCITATION_SETTINGS", "EXCITATION_DESCRIPTION", "THRUST_STAND_SETTINGS", "THRUST_COEFFICIENTS",
        "THRUST_STAND_DESCRIPTION", "experiment_names", "thrust_stand_settings", "run_excitation",
        "run_thrust_stand", "split_settings", "locked_spec", "LabRun", "run_locked", "sensor_model",
        "run_experiment", "to_dataset", "write_run"
    ),
    ".simulate": ("MODEL_PARAMS", "DEFAULT_MAX_STEP", "LockedModel", "Simulator"),
    ".fit": (
        "CORRELATION_LIMIT", "RANK_TOL", "MIN_RESIDUALS_PER_UNKNOWN", "FitError", "FitResult", "dataset_input",
        "fit_thrust_map", "nrmse_fit", "params_yaml", "write_params_yaml", "check_locked_columns",
        "datasets_summary", "apply_locked"
    ),
    ".closed_forms": (
        "Estimate", "DecayFit", "decay_fit", "PendulumReading", "pendulum_from_decay", "force_balance",
        "constant_velocity", "quadratic_fit"
    ),
    ".plots": ("plot_fit",),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
