# Study: robustness to a constant payload over a range, for the non-adaptive SMC as well as
# GRNN-SMC (claim robustness-payload, check (c); scararepro/data/claims.yaml; issue 21). The
# paper scenario of Experiment 1 with the payload constant (no mid-run step) at 0.5 kg (the
# scenario's own, the twin of each replicate), 5, 20 and 40 kg. Replicates draw what a real
# repetition varies (replicate_design, as study-saturations: initial error, start on the "8",
# friction) and the noise; a replicate's draws are shared by every mass and both controllers,
# so the extra IAE of a mass is IAE(mass) - IAE(0.5 kg) on the same replicate.
# Unit: the replicate pair (on seed) at a mass. Tracking lost: diverged, or IAE above 10 x the
# mean IAE of the same controller at 0.5 kg.
# 2 controllers x 4 masses x 5 replicates = 40 trials of T = 50 s (~10 s with the engine).
base: ../paper/exp1-controllers.yaml
description: >-
  Constant tip payload 0.5, 5, 20 or 40 kg, GRNN-SMC and the non-adaptive SMC on the same
  replicates (noise, initial error, start on the "8", friction): the extra IAE of a mass.
defaults:
  plant:
    payload: {change: null}
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
sweep:
  name: study-payload-range
  variants: [grnn_smc, nonadaptive_smc]
  grid:
    plant.payload.mass: [0.5, 5.0, 20.0, 40.0]   # [kg]; 0.5 = the scenario's own (the twin)
  replicates: 5
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed]
  unit: replicate
  exclusion:
    reference: {plant.payload.mass: 0.5}
    factor: 10
  replicate_design:
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
