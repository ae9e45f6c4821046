# The 1,000-sample sweep of docs/sweeps.md: robust-start's quantities on the first 4 s of scenario 3,
# three controllers. Short runs and no pole-placement design per run keep 3,000 runs within about
# half an hour on two shared cores; this file exists to show the machinery at that size.
name: start-4s
description: "first 4 s of scenario 3 from a swinging start to a target around [0.5, 0.5] m, with encoder noise"
scenario: scenario3
set: {duration: 4.0}
controllers:
  - {controller: lqr, preset: design1}
  - {controller: lqr, preset: design2}
  - {controller: nmpc, preset: n30}
uncertain:
  initial_state[2]: {dist: uniform, low: -0.2, high: 0.2}     # theta0 [rad]
  initial_state[3]: {dist: uniform, low: -0.4, high: 0.4}     # phi0 [rad]
  reference.steps[0].x: {dist: uniform, low: 0.2, high: 0.8}  # target x [m]
  reference.steps[0].y: {dist: uniform, low: 0.2, high: 0.8}  # target y [m]
  sensors.noise_std.x: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
  sensors.noise_std.y: {dist: lognormal, median: 0.0005, sigma: 0.7, clip: [0.0, 0.005]}
sampling: {method: sobol, samples: 1000, seed: 7}
report: {map: ["initial_state[3]", "reference.steps[0].x"]}
