# The lab rig (`lab`: eq. 18 motors, heavier trolley, guide friction, lag, delays, encoders, supervisor)
# with what is least known about it drawn around the nominal values the scenario declares: the motor
# lag, both delays, dropout, the guide's friction, the motors' strength and the load mass.
name: robust-lab
description: "lab with motor lag 20-60 ms, delays 0-20 ms each, dropout up to 3 %, c_y, motor strength 92-100 %, m1"
scenario: lab
controllers:
  - {controller: pole-placement, preset: poles1}
  - {controller: lqr, preset: design2}
  - {controller: nmpc, preset: n30}
uncertain:
  actuators.motor_tau: {dist: uniform, low: 0.02, high: 0.06}         # [s], nominal 0.04
  timing.command_delay: {dist: uniform, low: 0.0, high: 0.02}         # [s], nominal 0.01
  timing.measurement_delay: {dist: uniform, low: 0.0, high: 0.02}     # [s], nominal 0.01
  sensors.dropout: {dist: uniform, low: 0.0, high: 0.03}              # probability per sample
  params.c_y: {dist: lognormal, median: 1.0, sigma: 0.3, clip: [0.5, 2.0]}   # [N s/m], nominal 1.0
  actuators.thrust_scale: {dist: uniform, low: 0.92, high: 1.0}       # the plant's thrust over the believed map
  params.m1: {dist: uniform, low: 0.2, high: 0.45}                    # [kg], Table 1: 0.3
sampling: {method: sobol, samples: 64, seed: 5}
report: {map: [actuators.motor_tau, timing.command_delay]}
