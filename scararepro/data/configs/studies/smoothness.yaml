# Study: is sin(atan) "smoother" (Abstract, Sec. 1) where the saturations differ, at large
# |b2 r|? (claim chattering-high-frequency; scararepro/data/claims.yaml). Over a tracking run
# all three saturations share xi sign(r) and unit slope at 0; they differ in the initial
# transient and after a step. GRNN-SMC of Experiment 2 with the three saturations, no noise, a
# payload step of +10 kg at 5 s, over b2 and the initial error: 9 conditions, the unit of
# analysis. Series stored: the total variation of u is measured in [0, 1] s and [5, 6] s.
# Tracking lost: diverged, or IAE above 10 x the same saturation's at b2 = 5 (same initial error).
# 3 saturations x 3 b2 x 3 initial errors = 27 trials of T = 10 s.
# Expected runtime: ~10 s on 2 cores with the compiled engine, plus the series writes.
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with sat, tanh and sin(atan): the command's total variation in the initial transient
  and after a +10 kg step, over b2 and the initial error (9 conditions).
defaults:
  plant:
    payload: {mass: 0.5, change: {time: 5.0, mass: 10.5}}   # [s], [kg]
  timing: {T: 10.0}
sweep:
  name: study-smoothness
  grid:
    controller.gains.b2: [2.0, 5.0, 10.0]
    trajectory.initial_error: [[0.025, -0.025], [0.05, -0.05], [0.1, -0.1]]   # [rad]
  replicates: 1
  store_series: true
  exclusion:
    reference: {controller.gains.b2: 5.0}
    factor: 10
