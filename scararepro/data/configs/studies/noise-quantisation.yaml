# Study: sensor noise and encoder quantisation (plant.noise, plant.quantisation) against the
# three saturations of Experiment 2. Quantisation steps are 2*pi / 2^14 and 2*pi / 2^12 rad
# (14- and 12-bit encoders on the joint).
# 3 saturations x 4 noise levels x 3 quantisations x 10 replicates = 360 trials of T = 50 s.
# Expected runtime: ~30 s on 2 cores with the compiled engine.
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with the three saturations under measurement noise and quantisation.
sweep:
  name: study-noise-quantisation
  grid:
    plant.noise.q_std: [0.0, 1.0e-4, 5.0e-4, 1.0e-3]                     # [rad]
    plant.quantisation.q_step: [0.0, 3.834951969714103e-4, 1.5339807878856412e-3]  # [rad]
  replicates: 10
  base_seed: 0
