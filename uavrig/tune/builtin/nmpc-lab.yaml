# The NMPC (RTI, HPIPM, EKF) tuned for the lab rig: state and input weights, terminal weight and horizon
# whose worst cases over `robust-lab` settle fastest and fail least. The input set is the motor polytope
# (the lab rig's eq. 18 motors: the thesis's box allows 35 N of thrust, the rig gives 25.3 N).
# Uncompiled (compile: false): every new set of weights would otherwise build its own C library (about
# 40 s). Not pruned: without integral action no NMPC design settles once the motors are a few per cent
# weaker than the model (docs/sweeps.md, robust-load), so every design fails some samples early and
# pruning would stop every trial at its first failure, leaving the sampler nothing to learn from.
name: nmpc-lab
description: "NMPC weights, terminal weight and horizon tuned on robust-lab (motor polytope): CVaR90 of settling time and swing"
sweep: robust-lab
samples: 16
controller: {controller: nmpc, preset: n30, settings: {compile: false, input_set: motors}}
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
  N: {choices: [10, 15, 20, 30]}              # horizon
objective:
  cvar90(settling_time): 1.0
  cvar90(max_abs_phi): 2.0
constraints: ["success_rate >= 0.95"]
pruning: false
sampler: {kind: tpe, seed: 2, startup_trials: 8}
trials: 24
heldout:
  seed: 105
  samples: 64
  baselines:
    - {controller: nmpc, preset: n30, settings: {compile: false}, label: nmpc/n30}
    - {controller: nmpc, preset: n30, settings: {compile: false, input_set: motors}, label: nmpc/n30-motors}
