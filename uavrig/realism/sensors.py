"""The rig's sensors: what the controller measures, y = Q(y_true + noise), and the encoders' resolutions.

The four measured outputs are [x, y, theta, phi] (:data:`uavrig.coords.OUTPUT_NAMES`). Their
encoders and the resolutions derived from them are documented in ``docs/scenarios.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: x: AS5304 magnetic linear encoder, 160 pulses per 4.0 mm pole pair on a quadrature (A/B) output.
#: Counting every edge of both channels gives 4 counts per pulse: 640 counts per 4 mm = 6.25 um/count.
X_RESOLUTION = 4.0e-3 / (160 * 4)
#: y: optical incremental encoder (Megatron) on the shaft of a track roller. The thesis gives neither
#: its line count nor the roller diameter; we assume 500 lines per revolution (quadrature: 2000
#: counts/rev) on a 20 mm roller: pi * 20 mm / 2000 = 31.4 um/count. An assumption, stated in
#: docs/scenarios.md; override it with an explicit resolution if the rig's values are known.
Y_ROLLER_DIAMETER = 0.020
Y_COUNTS_PER_REV = 500 * 4
Y_RESOLUTION = math.pi * Y_ROLLER_DIAMETER / Y_COUNTS_PER_REV
#: theta, phi: AS5048A 12-bit magnetic angle encoders: 2 pi / 4096 = 1.53 mrad/count.
ANGLE_RESOLUTION = 2.0 * math.pi / 4096
ENCODER_RESOLUTIONS: dict[str, float] = {
    "x": X_RESOLUTION, "y": Y_RESOLUTION, "theta": ANGLE_RESOLUTION, "phi": ANGLE_RESOLUTION,
}


@dataclass(frozen=True)
class SensorModel:
    """Measurement y = Q(y_true + noise) of the four positions [x, y, theta, phi].

    Attributes:
        noise_std: Standard deviation of additive white Gaussian noise per output (4,) [m, m, rad, rad].
        resolution: Quantization step per output (4,) [m, m, rad, rad]; 0 means not quantized.

    """

    noise_std: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    resolution: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def noisy(self) -> bool:
        """True when any output has noise."""
        return any(s > 0 for s in self.noise_std)

    @property
    def quantized(self) -> bool:
        """True when any output is quantized."""
        return any(r > 0 for r in self.resolution)

    def measure(self, y_true: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Measured outputs (4,) from the true outputs y_true (4,); noise drawn from ``rng``."""
        y = np.array(y_true, dtype=float)
        if self.noisy:
            y = y + rng.standard_normal(4) * np.asarray(self.noise_std)
        if self.quantized:
            res = np.asarray(self.resolution)
            q = res > 0
            y[q] = np.round(y[q] / res[q]) * res[q]
        return y
