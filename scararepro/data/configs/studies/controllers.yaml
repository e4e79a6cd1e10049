# Study: does GRNN-SMC beat MLP-SMC (and both the non-adaptive SMC) beyond noise? (Table 1)
# The paper scenario of Experiment 1 (sin(atan) saturation, payload change at 25 s), with
# seeded sensor noise and the MLP's initial weights re-drawn per replicate, over a grid of
# the adaptation gains b3 (eq. 29) and b4 (eq. 30). The non-adaptive SMC ignores b3 and b4:
# its rows are the reference level at every grid point.
# 3 controllers x 3 b3 x 3 b4 x 30 replicates = 810 trials of T = 50 s.
# Expected runtime: ~1 min on 2 cores with the compiled engine.
base: ../paper/exp1-controllers.yaml
description: >-
  Non-adaptive SMC, GRNN-SMC and MLP-SMC over the adaptation gains b3, b4; 30 replicates
  (noise seed and MLP initialisation) per point.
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
