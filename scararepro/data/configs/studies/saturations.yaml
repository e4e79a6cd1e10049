# Study: is sin(atan) really "similar" to tanh, and is sat the worst? (Table 2, claim table2-similar)
# The paper scenario of Experiment 2 (GRNN-SMC, three saturations) with seeded sensor noise so
# that replicates differ, a constant payload (the mid-run change is its own study), and the
# gain b2 (inside the saturation, s(b2 r)) and the payload mass swept.
# 3 saturations x 4 b2 x 4 payloads x 30 replicates = 1440 trials of T = 50 s.
# Expected runtime: ~1.5 min on 2 cores with the compiled engine (~0.1 s per trial);
# ~3 h on the reference loop (scararepro sweep --engine reference).
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with sat, tanh and sin(atan): IAE over b2 and payload mass, 30 noise
  replicates per point, paired on seeds.
defaults:
  plant:
    payload: {change: null}          # constant payload, swept below
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}   # [rad], [rad/s] encoder-level noise (assumed)
sweep:
  name: study-saturations
  grid:
    controller.gains.b2: [2.0, 5.0, 10.0, 20.0]
    plant.payload.mass: [0.0, 0.5, 1.0, 2.0]       # [kg] tip payload
  replicates: 30
  base_seed: 0
