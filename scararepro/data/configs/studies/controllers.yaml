# Study: does GRNN-SMC beat MLP-SMC (and both the non-adaptive SMC) beyond noise? (Table 1)
# The paper scenario of Experiment 1 (sin(atan) saturation, payload change at 25 s), with
# seeded sensor noise and the MLP's initial weights re-drawn per replicate, over a grid of
# the adaptation gains b3 (eq. 29) and b4 (eq. 30). The non-adaptive SMC ignores b3 and b4:
# its rows are the reference level at every grid point.
# Replicates vary what a real repetition would (replicate_design, as study-saturations): the
# initial error (+-0.05 rad per joint), the start on the "8" (t0 in [0, 10) s) and the friction
# (viscous 1.1-1.3, Coulomb 1.3-1.7 x nominal), shared by the three controllers (paired).
# Unit of analysis: the replicate pair (on seed) within a grid point. Tracking lost: diverged,
# or IAE above 10 x the mean IAE of the same controller at the paper gains (b3 = 50, b4 = 0.5).
# 3 controllers x 3 b3 x 3 b4 x 30 replicates = 810 trials of T = 50 s.
# Expected runtime: ~1 min on 2 cores with the compiled engine.
base: ../paper/exp1-controllers.yaml
description: >-
  Non-adaptive SMC, GRNN-SMC and MLP-SMC over the adaptation gains b3, b4; 30 replicates
  (noise seed, MLP initialisation, initial error, start on the "8", friction) per point.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}   # [rad], [rad/s] (assumed)
sweep:
  name: study-controllers
  grid:
    controller.gains.b3: [10.0, 50.0, 200.0]
    controller.gains.b4: [0.1, 0.5, 2.0]
  replicates: 30
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed]
  unit: replicate
  exclusion:
    reference: {controller.gains.b3: 50.0, controller.gains.b4: 0.5}
    factor: 10
  replicate_design:            # what a real repetition varies besides the noise seed
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
