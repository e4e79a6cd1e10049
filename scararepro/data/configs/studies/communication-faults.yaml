# Study: communication faults between the control unit and the PC (paper, Sec. 1: the bounded
# sin(atan) "can prevent neural parameters from drifting due to control errors ... occasioned by
# communication errors"). Measurements or commands go stale for k = hold_samples samples, a fault
# starting with probability `rate` per sample (top-level `faults` section, docs/model.md 2.7).
# Does sin(atan) keep the GRNN weights (w_norm_*) and the error smaller than sat and tanh?
# 3 saturations x 3 rates x 2 targets x 10 replicates = 180 trials of T = 50 s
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
    faults.rate: [0.001, 0.01, 0.05]
    faults.target: [measurement, command]
  replicates: 10
  base_seed: 0
  seed_keys: [timing.seed, faults.seed]
