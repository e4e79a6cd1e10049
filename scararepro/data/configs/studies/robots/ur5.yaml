# Study: do the paper's claims hold on a 6-joint arm? (issue 23) The UR5 of
# configs/examples/ur5.yaml (MuJoCo plant 10 % heavier than the Pinocchio nominal model, with
# damping and dry friction the description lacks, a payload on the tool flange), on its three
# controllers (non-adaptive SMC, GRNN-SMC, MLP-SMC) with the three saturations, over b2 and the
# size of the mid-run payload step: does the observer lower the IAE (Table 1's claim), do the
# saturations rank as in Table 2 (sin(atan) similar to tanh, sat worst), and does sat chatter
# more (the chattering index per joint, metrics.json's chatter_pct_u1..6)?
# Replicates: the seeded sensor noise and the MLP's initial weights. Unit of analysis: the
# condition (b2 x payload step, 9 of them). Tracking lost: diverged.
# 3 controllers x 3 saturations x 3 b2 x 3 payload steps x 2 replicates = 162 trials of
# T = 10 s (payload step at 5 s).
# Not part of `make reproduce` (it needs the robots extra, which a plain install lacks, and CI's
# time): run it with `scararepro sweep configs/studies/robots/ur5.yaml` (or `make
# robot-studies`), then `scararepro report runs`. Expected runtime: ~30 s on 2 idle cores with
# the compiled n-joint loop (about 0.1 s per trial), ~1 h on the reference loop.
base: ../../examples/ur5.yaml
description: >-
  6-joint UR5 (MuJoCo plant, Pinocchio nominal model): SMC, GRNN-SMC and MLP-SMC with sat,
  tanh and sin(atan) over b2 and the payload step; 2 replicates (noise seed, MLP weights).
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}   # [rad], [rad/s] encoder-level noise (assumed)
    payload: {mass: 1.0, change: {time: 5.0, mass: 2.0}}
  timing: {T: 10.0}
sweep:
  name: study-robots-ur5
  grid:
    saturation.kind: [sat, tanh, sin_atan]
    controller.gains.b2: [2.0, 5.0, 10.0]
    plant.payload.change.mass: [2.0, 4.0, 8.0]     # [kg] after the step at 5 s
  replicates: 2
  base_seed: 0
  seed_keys: [timing.seed, controller.mlp.seed]
  unit: condition
