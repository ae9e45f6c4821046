# The lab scenario (lab.yaml) with a less reliable angle link: 2 % of the UART packets carrying the two
# angles are lost (the last reading is held), and 1 mrad of noise on each angle. Otherwise as lab.yaml:
# (the comments there give each value's reason; docs/lab.md says more)
name: lab-dropout
description: "lab with 2 % of the angle readings lost (UART packets) and 1 mrad angle noise"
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
  noise_std: {theta: 0.001, phi: 0.001}
  dropout: 0.02
  dropout_outputs: [theta, phi]
safety:
  enabled: true        # trip 0.05 m before an end of travel (predicted 0.3 s ahead), at 45 deg, or on a rate
seed: 1
controllers:
  pole-placement: {preset: poles1}
  lqr: {preset: design2}
  nmpc: {preset: n30}
