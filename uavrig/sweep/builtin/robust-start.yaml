# How the three default designs of scenario 3 (and the robust presets) stand a different start and
# target: the quadrotor and the load swinging at the start, another target position, noisy position
# encoders. The rig's parameters are those of Table 1 in every sample, so each controller's design is
# the same in all of them (and the NMPC's compiled functions are built once).
name: robust-start
description: "scenario 3 (12 s) from a swinging start to a target around [0.5, 0.5] m, with encoder noise"
scenario: scenario3
set: {duration: 12.0}
controllers:
  - {controller: pole-placement, preset: poles1}
  - {controller: lqr, preset: design2}
  - {controller: nmpc, preset: n30}
  # designed for the lab rig's latency (docs/robust.md)
  - {controller: pole-placement, preset: robust}
  - {controller: lqr, preset: robust}
uncertain:
  initial_state[2]: {dist: uniform, low: -0.2, high: 0.2}     # theta0 [rad]
  initial_state[3]: {dist: uniform, low: -0.4, high: 0.4}     # phi0 [rad]
  reference.steps[0].x: {dist: uniform, low: 0.2, high: 0.8}  # target x [m]
  reference.steps[0].y: {dist: uniform, low: 0.2, high: 0.8}  # target y [m]
  sensors.noise_std.x: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
  sensors.noise_std.y: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
sampling: {method: sobol, samples: 1000, seed: 7}
report: {map: ["initial_state[3]", "reference.steps[0].y"]}   # the target height and the swing decide success
