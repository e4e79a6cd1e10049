# Study: robust modifications of the adaptation laws (29)-(30) (Ioannou & Sun, ch. 8):
# sigma-modification, e-modification, dead zone and projection against the paper's laws
# (kind none), for GRNN-SMC and MLP-SMC, under sensor noise, stale measurements (communication
# faults, docs/model.md 2.7) and the payload change at 10 s; paired on seeds, compared with the
# same statistics as the saturations (report: "Robust adaptation comparison").
# 2 controllers x 5 laws x 30 replicates = 300 trials of T = 50 s.
# Expected runtime: < 1 min on 2 cores with the compiled engine (which covers every law).
base: ../paper/exp1-controllers.yaml
description: >-
  Robust adaptation (sigma-mod, e-mod, dead zone, projection) vs the paper's laws, for
  GRNN-SMC and MLP-SMC with noise and a payload change.
defaults:
  timing: {T: 50.0}
  faults: {rate: 0.01, hold_samples: 20, target: measurement, seed: 0}
  plant:
    payload: {change: {time: 10.0, mass: 1.5}}   # [s], [kg]
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}        # [rad], [rad/s]
sweep:
  name: study-robust-adaptation
  variants: [grnn_smc, mlp_smc]
  zip:
    controller.robust.kind:  [none, sigma, emod, deadzone, projection]
    controller.robust.sigma: [0.0, 0.05, 0.0, 0.0, 0.0]     # leakage [1/s] (times b3, b4)
    controller.robust.nu:    [0.0, 0.0, 0.5, 0.0, 0.0]
    controller.robust.d0:    [0.0, 0.0, 0.0, 0.01, 0.0]     # [rad/s] dead zone on |r_i|
    controller.robust.bound: [null, null, null, null, 5.0]  # ||W||_F bound per weight array
  replicates: 30
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed, faults.seed]
