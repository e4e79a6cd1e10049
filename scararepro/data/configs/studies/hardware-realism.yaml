# Study: which unmodelled hardware effect, at what level, gives Table 2's order? (issue 14)
# The paper's SR-800 finds sat the worst (IAE 482.7 against 424.8 for tanh, 442.6 for
# sin(atan)); our ideal plant finds sat the best (docs/model.md 6). Here Experiment 2 (GRNN-SMC,
# the three saturations, the same gains) runs on a plant with each effect of docs/model.md
# 2.3a-2.3e alone, over a range typical of an industrial SCARA, and in two combinations.
# The 33 points are one zipped axis; `notes` names each point (the report's label).
#   lag: the drive's current loop, 5-200 Hz;  rate limit: 2000 and 500 torque units/s;
#   delay: whole samples on the command (1-5) and the measurement (2);
#   elastic: joint stiffness over two decades (300-30000 per rad), damping ratio 0.05 of the
#     motor-side mode (D_i = 2 * 0.05 * sqrt(K J_m,i), J_m = (0.5, 0.1): assumed), motor-side
#     encoder (the plant.elasticity defaults);
#   encoder: 12/16/20-bit quantisation (2 pi / 2^bits rad) with dq from the backward
#     difference, unfiltered or through a 100 or 30 Hz low-pass;
#   stiction: stick-slip dry friction, static level 1.0 or 1.5 x Coulomb, Stribeck 0.02 rad/s.
# No point is chosen to match a row: the grid was written before any of it ran, and the
# verdict rule (docs/model.md 6.1) was fixed with it. Replicates differ by seeded position
# noise of 1e-5 rad (a 19-bit encoder's level; no velocity noise, so that the difference
# estimate is comparable) and by what a real repetition varies (replicate_design, as
# study-saturations: initial error, start on the "8", friction), paired on seed: the per-plant
# intervals are over repetitions of the experiment, not over noise draws only.
# 3 saturations x 33 points x 10 replicates = 990 trials of T = 50 s, substeps 2 (the
# stiffest joint needs h < 0.7 ms).
# Expected runtime: ~2 min on 2 cores with the compiled engine.
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with sat, tanh and sin(atan) on a plant with actuator lag, delay, joint
  elasticity, encoder-differentiated velocity or stiction: where does the paper's order
  tanh < sin(atan) < sat come out?
defaults:
  plant:
    noise: {q_std: 1.0e-5, dq_std: 0.0}
  timing: {substeps: 2}
sweep:
  name: study-hardware-realism
  zip:
    notes: [
      "ideal plant", "lag 200 Hz", "lag 100 Hz", "lag 50 Hz", "lag 20 Hz", "lag 10 Hz",
      "lag 5 Hz", "rate limit 2000/s", "rate limit 500/s", "command delay 1", "command delay 2",
      "command delay 3", "command delay 5", "measurement delay 2", "delay 2 + 2",
      "elastic K 300", "elastic K 1000", "elastic K 3000", "elastic K 10000", "elastic K 30000",
      "encoder 12 bit, diff", "encoder 12 bit, diff 100 Hz", "encoder 12 bit, diff 30 Hz",
      "encoder 16 bit, diff", "encoder 16 bit, diff 100 Hz", "encoder 16 bit, diff 30 Hz",
      "encoder 20 bit, diff", "encoder 20 bit, diff 100 Hz", "encoder 20 bit, diff 30 Hz",
      "stiction 1.0", "stiction 1.5", "drive A: 100 Hz, delay 1, K 10000, 20 bit 100 Hz",
      "drive B: 50 Hz, delay 2, 16 bit 100 Hz, stiction 1.5"]
    plant.actuator.bandwidth: [
      null, 200, 100, 50, 20, 10, 5, null, null, null, null, null, null, null, null, null, null,
      null, null, null, null, null, null, null, null, null, null, null, null, null, null, 100,
      50]
    plant.actuator.rate_limit: [
      null, null, null, null, null, null, null, 2000, 500, null, null, null, null, null, null,
      null, null, null, null, null, null, null, null, null, null, null, null, null, null, null,
      null, null, null]
    plant.delay.command: [
      0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 3, 5, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
      0, 1, 2]
    plant.delay.measurement: [
      0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
      0, 0, 0]
    plant.elasticity.stiffness: [
      null, null, null, null, null, null, null, null, null, null, null, null, null, null, null,
      300, 1000, 3000, 10000, 30000, null, null, null, null, null, null, null, null, null, null,
      null, 10000, null]
    plant.elasticity.damping: [
      [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
      [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
      [0.0, 0.0], [1.2247, 0.5477], [2.2361, 1.0], [3.873, 1.7321], [7.0711, 3.1623],
      [12.2474, 5.4772], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
      [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [7.0711, 3.1623], [0.0, 0.0]]
    plant.velocity.estimate: [
      "measured", "measured", "measured", "measured", "measured", "measured", "measured",
      "measured", "measured", "measured", "measured", "measured", "measured", "measured",
      "measured", "measured", "measured", "measured", "measured", "measured", "difference",
      "difference", "difference", "difference", "difference", "difference", "difference",
      "difference", "difference", "measured", "measured", "difference", "difference"]
    plant.velocity.cutoff: [
      null, null, null, null, null, null, null, null, null, null, null, null, null, null, null,
      null, null, null, null, null, null, 100, 30, null, 100, 30, null, 100, 30, null, null, 100,
      100]
    plant.quantisation.q_step: [
      0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
      0.0, 0.0, 0.0015339807878856412, 0.0015339807878856412, 0.0015339807878856412,
      9.587379924285257e-05, 9.587379924285257e-05, 9.587379924285257e-05, 5.992112452678286e-06,
      5.992112452678286e-06, 5.992112452678286e-06, 0.0, 0.0, 5.992112452678286e-06,
      9.587379924285257e-05]
    plant.friction.stick: [
      null, null, null, null, null, null, null, null, null, null, null, null, null, null, null,
      null, null, null, null, null, null, null, null, null, null, null, null, null, null,
      {static_scale: 1.0, stribeck_velocity: 0.02}, {static_scale: 1.5, stribeck_velocity: 0.02},
      null, {static_scale: 1.5, stribeck_velocity: 0.02}]
  replicates: 10
  base_seed: 0
  unit: replicate            # replicates draw the design below: the replicate pair per plant
  exclusion:                 # the tracking-lost rule of docs/model.md 6.1
    reference: {notes: ideal plant}
    factor: 10
  replicate_design:            # what a real repetition varies besides the noise seed
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
