# Study: "the selection of the neural net structure of the estimator can improve the
# accuracy" (claim observer-structure, scararepro/data/claims.yaml).
# The paper scenario of Experiment 1 with seeded sensor noise and a constant payload; one
# zip axis of five observer structures, each point giving a GRNN structure (grid points per
# input, spread) and an MLP hidden width, so that every trial of both variants is distinct
# (point 3 is the paper scenario's structure for both).
# Replicates vary what a real repetition would (replicate_design, as study-saturations): initial
# error, start on the "8", friction. Unit: the replicate pair (on seed). Tracking lost: diverged,
# or IAE above 10 x the mean IAE of the same observer at the paper structure (point 3).
# 2 observers x 5 structures x 30 replicates = 300 trials of T = 50 s, the paper scenario's
# duration (it was 10 s, one period, which ranked early learning only: issue 21).
# Expected runtime: see docs/sweeps.md (measured).
base: ../paper/exp1-controllers.yaml
description: >-
  GRNN grid points and spread, MLP hidden width: IAE of GRNN-SMC and MLP-SMC over five
  observer structures, 30 noise replicates each, paired on seeds.
defaults:
  plant:
    payload: {change: null}
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}   # [rad], [rad/s] as the other studies
sweep:
  name: study-observer-structure
  variants: [grnn_smc, mlp_smc]
  zip:
    controller.grnn.points: [[2, 2, 2, 2], [3, 3, 2, 2], [3, 3, 2, 2], [3, 3, 2, 2], [4, 4, 3, 3]]
    controller.grnn.spread: [1.0, 0.5, 1.0, 2.0, 1.0]
    controller.mlp.hidden: [5, 10, 20, 40, 80]
  replicates: 30
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed]
  unit: replicate
  exclusion:
    reference: {controller.mlp.hidden: 20}   # point 3, the paper scenario's structure
    factor: 10
  replicate_design:            # what a real repetition varies besides the noise seed
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
