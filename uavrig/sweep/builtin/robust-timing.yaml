# How the three default designs of scenario 3 (and the robust presets) stand the timing of a real rig:
# a transport delay of the command, a late measurement, lost readings, a motor lag, noisy position
# encoders. The designs know none of it (they are made on the ideal model); the robust presets know
# the lab rig's nominal latency, not each sample's (docs/robust.md); the rig's parameters are Table 1
# in every sample.
name: robust-timing
description: "scenario 3 with command and measurement delays up to 20 ms, dropout up to 5 %, motor lag up to 30 ms, encoder noise"
scenario: scenario3
controllers:
  - {controller: pole-placement, preset: poles1}
  - {controller: lqr, preset: design2}
  - {controller: nmpc, preset: n30}
  # designed for the lab rig's latency (docs/robust.md)
  - {controller: pole-placement, preset: robust}
  - {controller: lqr, preset: robust}
uncertain:
  timing.command_delay: {dist: uniform, low: 0.0, high: 0.02}       # [s]
  timing.measurement_delay: {dist: uniform, low: 0.0, high: 0.02}   # [s]
  sensors.dropout: {dist: uniform, low: 0.0, high: 0.05}            # probability per sample
  actuators.motor_tau: {dist: uniform, low: 0.0, high: 0.03}        # [s]
  sensors.noise_std.x: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
  sensors.noise_std.y: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
sampling: {method: sobol, samples: 256, seed: 3}
report: {map: [timing.command_delay, timing.measurement_delay]}
