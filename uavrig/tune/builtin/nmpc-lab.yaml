# The NMPC (RTI, HPIPM, EKF) tuned for the lab rig: around the `robust` preset (the motor polytope,
# offset-free action, the lag and the delays in the prediction, a motor-rate penalty; docs/nmpc.md),
# the state and input weights, the terminal weight, the horizon, the rate penalty and the motor lag
# the prediction assumes, whose worst cases over `robust-lab` settle fastest while 95 % succeed.
# Offset-free action stays on: without it no NMPC design settles once the motors are a few per cent
# weaker than the model (docs/sweeps.md, robust-load). The modelled lag stays at or below 45 ms: a
# model lag longer than the plant's over-compensates (docs/nmpc.md, "The robust preset").
# Uncompiled (compile: false): every new set of weights would otherwise build its own C library (about
# 40 s); the uncompiled functions give the same closed loop to round-off.
name: nmpc-lab
description: "NMPC weights, horizon, rate penalty and modelled lag tuned on robust-lab around the robust preset: CVaR90 of settling time and swing"
sweep: robust-lab
samples: 16
controller: {controller: nmpc, preset: robust, settings: {compile: false}}
space:
  Q[0]: {low: 1, high: 1000, log: true}       # x
  Q[1]: {low: 1, high: 1000, log: true}       # y
  Q[2]: {low: 0.1, high: 1000, log: true}     # theta
  Q[3]: {low: 0.1, high: 1000, log: true}     # phi
  Q[4]: {low: 0.1, high: 100, log: true}      # x rate
  Q[5]: {low: 0.1, high: 100, log: true}      # y rate
  Q[6]: {low: 0.1, high: 100, log: true}      # theta rate
  Q[7]: {low: 0.1, high: 100, log: true}      # phi rate
  R[0]: {low: 1.0e-4, high: 1.0, log: true}   # thrust
  R[1]: {low: 1.0e-4, high: 1.0, log: true}   # torque
  gamma: {low: 1, high: 100, log: true}       # terminal weight factor
  N: {choices: [15, 20, 30]}                  # horizon
  rate_weight[0]: {low: 0.01, high: 1.0, log: true}   # motor-rate penalty on T
  rate_weight[1]: {low: 0.5, high: 20, log: true}     # ... and on M
  latency.motor_tau: {low: 0.01, high: 0.045}         # [s] the motor lag the prediction assumes
objective:
  cvar90(settling_time): 1.0
  cvar90(max_abs_phi): 2.0
constraints: ["success_rate >= 0.95"]
sampler: {kind: tpe, seed: 2, startup_trials: 8}
trials: 24
heldout:
  seed: 105
  samples: 64
  baselines:
    - {controller: nmpc, preset: n30, settings: {compile: false}, label: nmpc/n30}
    - {controller: nmpc, preset: n30, settings: {compile: false, input_set: motors}, label: nmpc/n30-motors}
    - {controller: nmpc, preset: robust, settings: {compile: false}, label: nmpc/robust}
