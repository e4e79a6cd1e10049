# Study: communication faults between the control unit and the PC (paper, Sec. 1: the bounded
# sin(atan) "can prevent neural parameters from drifting due to control errors ... occasioned by
# communication errors"). Measurements or commands go stale for k = hold_samples samples, a fault
# starting with probability `rate` per sample (top-level `faults` section, docs/model.md 2.7).
# Does sin(atan) keep the GRNN weights (w_norm_*) and the error smaller than sat and tanh?
# Replicates draw the fault times and the noise and (replicate_design, as study-saturations) the
# initial error, the start on the "8" and the friction. Unit: the condition (rate x target).
# Tracking lost: diverged, or IAE above 10 x the mean IAE of the same saturation and target
# without faults (rate 0, the reference point).
# 3 saturations x 4 rates x 2 targets x 10 replicates = 240 trials of T = 50 s
# (~1 min with the compiled engine on 2 cores).
base: ../paper/exp2-saturations.yaml
description: Dropped / stale measurements and commands at several rates, GRNN-SMC x 3 saturations.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
  faults: {rate: 0.0, hold_samples: 20, target: measurement, seed: 0}
sweep:
  name: study-communication-faults
  grid:
    faults.rate: [0.0, 0.001, 0.01, 0.05]
    faults.target: [measurement, command]
  replicates: 10
  base_seed: 0
  seed_keys: [timing.seed, faults.seed]
  unit: condition
  exclusion:
    reference: {faults.rate: 0.0}
    factor: 10
  replicate_design:            # what a real repetition varies besides the noise seed
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
