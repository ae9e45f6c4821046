# Thesis scenario 2 (sec. 2.9.3): vertical take-off, reference [x, y] = [0.0, 0.5] m from rest at the origin.
# 20 s: the slowest presets need more than 10 s to settle.
name: scenario2
description: "thesis scenario 2: vertical take-off to [x, y] = [0.0, 0.5] m from rest, 20 s"
duration: 20.0
initial_state: [0, 0, 0, 0, 0, 0, 0, 0]
reference:
  steps:
    - {t: 0.0, x: 0.0, y: 0.5}
seed: 0
controllers:
  pole-placement: {preset: poles1}
  lqr: {preset: design2}
  nmpc: {preset: n30}
