# The built-in sweep robust-timing (uavrig/sweep/builtin/) with its controller list replaced by the NMPC entry below:
# the same samples, for the NMPC's additions (docs/nmpc.md, "Offset-free NMPC on a late rig").
name: robust-timing
description: "scenario 3 with command and measurement delays up to 20 ms, dropout up to 5 %, motor lag up to 30 ms, encoder noise"
scenario: scenario3
controllers:
  - {controller: nmpc, preset: robust}
uncertain:
  timing.command_delay: {dist: uniform, low: 0.0, high: 0.02}       # [s]
  timing.measurement_delay: {dist: uniform, low: 0.0, high: 0.02}   # [s]
  sensors.dropout: {dist: uniform, low: 0.0, high: 0.05}            # probability per sample
  actuators.motor_tau: {dist: uniform, low: 0.0, high: 0.03}        # [s]
  sensors.noise_std.x: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
  sensors.noise_std.y: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
sampling: {method: sobol, samples: 256, seed: 3}
report: {map: [timing.command_delay, timing.measurement_delay]}
