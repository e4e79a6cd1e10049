# Study: robustness to a payload change measured against twin runs without it (claim
# robustness-payload; scararepro/data/claims.yaml). Each draw fixes a change time; every draw
# runs three payload masses after the change: 0.5 kg (the scenario's own mass, i.e. no change:
# the twin), 1.0 kg (the paper scenario's step, +0.5 kg) and 40 kg (+39.5 kg, a change sized to
# matter in this model: the mismatch the observer learns is about 50 times the +0.5 kg step).
# Same noise seed within a draw, so the extra IAE of a change is IAE(change) - IAE(twin).
# The unit of analysis is the draw (its change time); a mid-run payload step is our reading of
# the paper's "variations in the dynamics" (docs/model.md 4). Tracking lost: diverged, or IAE
# above 10 x the twin's (same controller and draw).
# 2 controllers x 3 masses x 8 draws = 48 trials of T = 50 s.
# Expected runtime: ~10 s on 2 cores with the compiled engine.
base: ../paper/exp1-controllers.yaml
description: >-
  Payload change at a drawn time to 0.5 kg (twin: no change), 1.0 kg (the paper step) or 40 kg,
  GRNN-SMC and the non-adaptive SMC on the same draws and noise.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
sweep:
  name: study-payload-twins
  variants: [grnn_smc, nonadaptive_smc]
  grid:
    plant.payload.change.mass: [0.5, 1.0, 40.0]   # [kg] after the change; 0.5 = twin
  random:
    n: 8
    seed: 21
    params:
      plant.payload.change.time: {dist: uniform, low: 15.0, high: 35.0}   # [s]
  replicates: 1
  base_seed: 0
  exclusion:
    reference: {plant.payload.change.mass: 0.5}   # the twin, per draw
    factor: 10
