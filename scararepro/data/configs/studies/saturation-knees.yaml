# Study: is sat the worst when the saturations are compared at matched knees rather than at
# equal gains? (claim table2-similar, check (d); scararepro/data/claims.yaml; issue 21.)
# At equal b2, sat >= tanh >= sin(atan) pointwise (docs/model.md 6), so sat corrects the most and
# cannot come out worst in an ideal plant. Matched knees: the knee of s is the |x| at which s(x)
# reaches 90 % of its bound (sat 0.9, tanh atanh(0.9) = 1.4722, sin(atan) 0.9 / sqrt(0.19) =
# 2.0647), and each saturation gets the b2 that puts its knee at the same |r| as sat's at
# b2 = 2, 5 and 10 (r_k = 0.45, 0.18, 0.09): b2 = x_k(s) / r_k. The rule was fixed before the
# study ran; the b2 values are computed from it (rounded to 5-6 significant digits).
# GRNN-SMC of Experiment 2, constant payload 0.5 kg, seeded noise; replicates draw the initial
# error, the start on the "8" and the friction (replicate_design, as study-saturations).
# Unit: the replicate pair (on seed) within a knee. Tracking lost: diverged, or IAE above 10 x
# the mean IAE of the three saturations at the paper gain's knee (r_k = 0.18).
# 3 saturations x 3 knees x 10 replicates = 90 trials of T = 50 s (~15 s with the engine).
base: ../paper/exp2-saturations.yaml
description: >-
  GRNN-SMC with sat, tanh and sin(atan), each at the b2 that puts its 90 % knee at the same
  |r| (three knee levels), 10 replicates (noise, initial error, start on the "8", friction).
defaults:
  plant:
    payload: {mass: 0.5, change: null}
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
sweep:
  name: study-saturation-knees
  variants: [sin_atan]
  zip:
    notes: ["knee 0.45", "knee 0.45", "knee 0.45", "knee 0.18", "knee 0.18", "knee 0.18",
            "knee 0.09", "knee 0.09", "knee 0.09"]
    saturation.kind: [sat, tanh, sin_atan, sat, tanh, sin_atan, sat, tanh, sin_atan]
    controller.gains.b2: [2.0, 3.2716, 4.58832, 5.0, 8.179, 11.4708, 10.0, 16.358, 22.9416]
  replicates: 10
  base_seed: 0
  unit: replicate
  exclusion:
    reference: {notes: "knee 0.18"}
    factor: 10
  replicate_design:
    seed: 20
    draws:
      trajectory.initial_error: {dist: uniform, low: -0.05, high: 0.05, size: 2}   # [rad]
      trajectory.phase: {dist: uniform, low: 0.0, high: 10.0,                       # t0 [s]
                         scale: [0.6283185307179586, 1.2566370614359172]}         # omega [rad/s]
      plant.friction.viscous_scale: {dist: uniform, low: 1.1, high: 1.3}
      plant.friction.coulomb_scale: {dist: uniform, low: 1.3, high: 1.7}
