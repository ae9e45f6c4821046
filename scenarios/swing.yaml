# Load-swing rejection: the load starts deflected by 0.3 rad (absolute angle), the rig at rest at the
# origin; the reference is to hold the position there.
name: swing
description: "load-swing rejection: initial phi = 0.3 rad, hold the origin, 15 s"
duration: 15.0
initial_state: {phi: 0.3}
reference:
  steps:
    - {t: 0.0, x: 0.0, y: 0.0}
seed: 0
