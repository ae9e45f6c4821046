# The built-in sweep robust-load (uavrig/sweep/builtin/) with its controller list replaced by the NMPC entry below:
# the same samples, for the NMPC's additions (docs/nmpc.md, "Offset-free NMPC on a late rig").
name: robust-load
description: "scenario 3 with load mass m1 0.1-0.8 kg, guide damping c_y around 0.3 N s/m, motors up to 10 % weaker"
scenario: scenario3
controllers:
  - {controller: nmpc, preset: n30, settings: {offset_free: true}}
uncertain:
  params.m1: {dist: uniform, low: 0.1, high: 0.8}
  params.c_y: {dist: lognormal, median: 0.3, sigma: 0.5, clip: [0.05, 2.0]}
  actuators.thrust_scale: {dist: uniform, low: 0.9, high: 1.0}   # motors up to 10 % weaker than the design believes
sampling: {method: sobol, samples: 256, seed: 1}
report: {map: [actuators.thrust_scale, params.m1]}
