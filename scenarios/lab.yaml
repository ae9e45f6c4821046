# The thesis's lab test (sec. 2.12), as the real rig would run it: scenario 3's diagonal move on the rig
# with its measured motors, a heavier trolley, more friction on the vertical guide, motor lag and the
# BeagleBone Blue's delays. Each value below is an assumption with its reason (docs/lab.md says more):
name: lab
description: "the lab test: scenario 3 on the real rig (eq. 18 motors, m3 1.2 kg, c_y 1.0, lag, delays, supervisor)"
duration: 20.0
reference:
  steps:
    - {t: 0.0, x: 0.5, y: 0.5}
params:
  m3: 1.2              # the trolley "too heavy" (sec. 2.12): plywood, rollers, shafts, encoder, cabling
  c_y: 1.0             # "high friction coefficient c_y": 0.3 was fitted at one constant speed only
  thrust_max: 12.663   # eq. 18's peak (1.291 kgf per motor), not the catalogue's 1.8 kgf
actuators:
  thrust_map: eq18     # the measured thrust curve; the controller's thrust demand goes through its inverse
  quantization_us: 1   # the servo PWM's 1 us steps (0.18 of the Servo block's 0..180)
  motor_tau: 0.04      # BLDC + 10x5 propeller spin-up, typically 20-60 ms for this size
timing:
  command_delay: 0.01  # the ESC acts on the next 50 Hz PWM frame: 10 ms on average
  measurement_delay: 0.01  # angles read over SPI by the NodeMCU and sent over UART to the BeagleBone
sensors:
  quantization: encoders   # x 6.25 um, y 31.4 um, angles 2 pi / 4096
  absolute_angles: true    # the AS5048A's 12-bit absolute angle, unwrapped and zeroed at the start
safety:
  enabled: true        # trip 0.05 m before an end of travel (predicted 0.3 s ahead), at 45 deg, or on a rate
seed: 0
controllers:
  pole-placement: {preset: poles1}
  lqr: {preset: design2}
  nmpc: {preset: n30}
