"""Scenarios: the schema and its checked loading, position references, anti-swing shaping (docs/scenarios.md,
docs/shaping.md).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".schema": (
        "ControllerChoice", "LoadImpulse", "Scenario", "ScenarioError", "builtin_scenarios", "list_scenarios",
        "load_scenario"
    ),
    ".references": ("Waypoint", "StepReference", "WaypointReference"),
    ".shaping": (
        "SHAPERS", "SHAPINGS", "AXES", "MIN_JERK_V_MAX", "MIN_JERK_A_MAX", "EI_TOLERANCE",
        "MIN_JERK_PEAK_VELOCITY", "MIN_JERK_PEAK_ACCELERATION", "Shaper", "residual_vibration", "zv", "zvd",
        "ei", "make_shaper", "min_jerk_duration", "min_jerk", "min_jerk_derivatives", "climb_acceleration",
        "MODES", "pendulum_mode", "open_rig_mode", "ShapedReference", "MinJerkReference", "SMOOTH9",
        "SMOOTH9_PEAK_VELOCITY", "SMOOTH9_PEAK_ACCELERATION", "smooth9", "smooth9_derivatives",
        "SwingFreeReference", "project", "PerAxisReference", "describe", "target_reference"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
