# Realistic sensing and a push on the load: Gaussian noise on the four measured positions, the rig's
# encoder resolutions (x 6.25 um, y 31.4 um, theta and phi 1.53 mrad; see docs/scenarios.md), and a
# 2 N horizontal force on the load for 0.1 s at t = 12 s, after the move to [0.5, 0.5] has settled.
name: disturbance
description: "scenario 3 with sensor noise, encoder quantization and a 2 N x 0.1 s push on the load at 12 s"
duration: 20.0
reference:
  steps:
    - {t: 0.0, x: 0.5, y: 0.5}
sensors:
  noise_std: {x: 0.0005, y: 0.0005, theta: 0.002, phi: 0.002}
  quantization: encoders
disturbances:
  - {type: load_impulse, t: 12.0, duration: 0.1, force: [2.0, 0.0]}
seed: 1
