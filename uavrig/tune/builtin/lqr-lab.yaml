# LQR with integral action and Kalman filter, tuned for the lab rig: the weights whose worst cases over
# `robust-lab` (motor lag, delays, dropout, friction, weaker motors, load mass) settle fastest while
# 95 % of the samples succeed; checked on 64 other samples beside the thesis's designs and the `robust`
# preset. The design model has latency (the `latency` setting, docs/robust.md): its motor lag and its
# two delays are searched too, around the lab rig's (40 ms, 10 ms, 10 ms), as one design for every sample.
name: lqr-lab
description: "LQR Q/R diagonals and design latency tuned on robust-lab: CVaR90 of settling time and swing, success >= 95 %"
sweep: robust-lab
samples: 16
controller: {controller: lqr, preset: design2, settings: {latency: {motor_tau: 0.04, command_delay: 0.01, measurement_delay: 0.01}}}
space:
  Q[0]: {low: 0.1, high: 1000, log: true}     # x
  Q[1]: {low: 0.1, high: 1000, log: true}     # y
  Q[2]: {low: 0.01, high: 100, log: true}     # theta
  Q[3]: {low: 0.01, high: 100, log: true}     # phi
  Q[4]: {low: 0.01, high: 100, log: true}     # x rate
  Q[5]: {low: 0.01, high: 100, log: true}     # y rate
  Q[6]: {low: 0.01, high: 100, log: true}     # theta rate
  Q[7]: {low: 0.01, high: 100, log: true}     # phi rate
  Q[8]: {low: 0.1, high: 1000, log: true}     # integral of the x error
  Q[9]: {low: 0.1, high: 1000, log: true}     # integral of the y error
  R[0]: {low: 1.0e-4, high: 1.0, log: true}   # thrust rate
  R[1]: {low: 1.0e-4, high: 1.0, log: true}   # torque rate
  latency.motor_tau: {low: 0.01, high: 0.06}          # [s] the motor lag the design assumes
  latency.command_delay: {low: 0.0, high: 0.02}       # [s]
  latency.measurement_delay: {low: 0.0, high: 0.02}   # [s]
objective:
  cvar90(settling_time): 1.0                  # [s]; a run that fails counts as never settled (20 s)
  cvar90(max_abs_phi): 2.0                    # [rad]: 0.1 rad of swing weighs as 0.2 s
constraints: ["success_rate >= 0.95"]
sampler: {kind: tpe, seed: 1, startup_trials: 10}
trials: 40
heldout:
  seed: 105
  samples: 64
  baselines:
    - {controller: lqr, preset: design1}
    - {controller: lqr, preset: design2}
    - {controller: lqr, preset: design3}
    - {controller: lqr, preset: robust}
