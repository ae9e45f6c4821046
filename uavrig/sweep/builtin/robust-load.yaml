# How the three default designs of scenario 3 (thesis Table 1), and the robust presets, stand a
# different load, a stiffer vertical guide and weaker motors. Each sample is scenario 3 with these
# parameters; the controllers are designed on each sample's m1 and c_y (a scenario's params build the
# plant and the design), while the weaker motors (actuators.thrust_scale, the plant's thrust over the
# map's) are the plant's alone.
name: robust-load
description: "scenario 3 with load mass m1 0.1-0.8 kg, guide damping c_y around 0.3 N s/m, motors up to 10 % weaker"
scenario: scenario3
controllers:
  - {controller: pole-placement, preset: poles1}
  - {controller: lqr, preset: design2}
  # compiled once for every sample: the NMPC's compiled functions take the rig parameters as an input
  - {controller: nmpc, preset: n30}
  # designed for the lab rig's latency (docs/robust.md)
  - {controller: pole-placement, preset: robust}
  - {controller: lqr, preset: robust}
uncertain:
  params.m1: {dist: uniform, low: 0.1, high: 0.8}
  params.c_y: {dist: lognormal, median: 0.3, sigma: 0.5, clip: [0.05, 2.0]}
  actuators.thrust_scale: {dist: uniform, low: 0.9, high: 1.0}   # motors up to 10 % weaker than the design believes
sampling: {method: sobol, samples: 256, seed: 1}
report: {map: [actuators.thrust_scale, params.m1]}
