# Study: does the bounded sin(atan) keep the neural weights from drifting under communication
# faults (Sec. 1, "the main novelty of this work"; claim weight-drift,
# scararepro/data/claims.yaml)? The control it needs: the same GRNN-SMC whose adaptation laws
# (29)-(30) are driven by the unbounded b2 r (controller.adaptation_signal: linear, docs/model.md
# 2.2) instead of sin(atan(b2 r)). Faults (docs/model.md 2.7) at two rates on measurements or
# commands; replicates draw the fault times (faults.seed), the noise, and (replicate_design, as
# study-saturations) the initial error, the start on the "8" and the friction, so they are real
# repetitions; unit: the replicate pair (on seed) within each condition. The fault-free rate 0 is
# the reference point of the tracking-lost rule (diverged, or IAE above 10 x the fault-free
# trial's of the same signal and target); the claim is judged on the faulty rates only.
# 2 adaptation signals x 3 rates x 2 targets x 5 replicates = 60 trials of T = 50 s.
# Expected runtime: ~10 s on 2 cores with the compiled engine.
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with sin(atan): adaptation driven by sin(atan(b2 r)) or by the unbounded b2 r, under
  stale measurements or commands; weight norms and divergences.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
  faults: {rate: 0.0, hold_samples: 20, target: measurement, seed: 0}
sweep:
  name: study-weight-drift
  variants: [sin_atan]
  grid:
    controller.adaptation_signal: [saturation, linear]
    faults.rate: [0.0, 0.01, 0.05]
    faults.target: [measurement, command]
  replicates: 5
  base_seed: 0
  seed_keys: [timing.seed, faults.seed]
  unit: replicate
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
