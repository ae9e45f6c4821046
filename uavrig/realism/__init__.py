"""The real rig: its scenario keys as checked data, the rig with its imperfections, propeller and ESC maps, the
measurement chain, sensors and the travel supervisor (docs/lab.md).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".settings": (
        "ACTUATOR_KEYS", "DEFAULT_REALISM", "SAFETY_KEYS", "SENSOR_KEYS", "TIMING_KEYS", "TOP_KEYS", "Realism",
        "parse"
    ),
    ".rig": ("CommandDelay", "RealRig", "make_rig", "realism_of", "rig_class"),
    ".actuators": (
        "EQ18_COEFFICIENTS", "KGF", "EscChain", "EscChainSettings", "EscCommand", "LinearThrustMap",
        "QuadraticThrustMap", "TableThrustMap", "ThrustMap", "ThrustMapError", "eq18", "lag_step_response"
    ),
    ".measurement": ("ANGLE_COUNTS", "DelayLine", "Dropout", "EncoderModel", "Encoders", "absolute_reading", "hermite"),
    ".sensors": (
        "X_RESOLUTION", "Y_ROLLER_DIAMETER", "Y_COUNTS_PER_REV", "Y_RESOLUTION", "ANGLE_RESOLUTION",
        "ENCODER_RESOLUTIONS", "SensorModel"
    ),
    ".supervisor": ("SAFE_ACTIONS", "Supervisor", "SupervisorSettings", "Trip"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
