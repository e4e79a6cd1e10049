# Study: robustness to a payload change partway through the run (the paper's "dynamics
# variations"). Each draw changes the tip payload from the scenario's 0.5 kg to a random mass
# at a random time; the three controllers of Experiment 1 run on the same draws and seeds.
# 3 controllers x 20 draws x 5 replicates = 300 trials of T = 50 s.
# Expected runtime: ~30 s on 2 cores with the compiled engine.
base: ../paper/exp1-controllers.yaml
description: >-
  Payload change partway (random new mass and time), three controllers on the same draws.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
sweep:
  name: study-payload-change
  random:
    n: 20
    seed: 2024
    params:
      plant.payload.change.mass: {dist: uniform, low: 0.0, high: 3.0}    # [kg]
      plant.payload.change.time: {dist: uniform, low: 5.0, high: 45.0}   # [s]
  replicates: 5
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed]
