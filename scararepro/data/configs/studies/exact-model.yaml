# Study: the Lyapunov function of the stability proof, eq. (24), along exact-model trials
# (claim asymptotic-convergence; scararepro/data/claims.yaml).
# GRNN-SMC of Experiment 1 on a plant equal to the controller's model: printed Coriolis,
# nominal friction with the controller's own discontinuous Coulomb sign() (coulomb_width 0, so
# no tanh-vs-sign mismatch at velocity reversals), no payload, no noise. delta = 0, so the ideal
# weights are 0 and eq. (24) is computed exactly from the series. Sample time swept: the proof is
# in continuous time, so whatever rise of L - 2/b2 is left must go to 0 as Ts -> 0.
# Two exact models (zip): the one above (sign() Coulomb in plant and controller), and a
# Coulomb-free one (plant.friction.coulomb_scale 0 and controller.nominal.coulomb [0, 0]: no
# discontinuity at velocity reversals at all), on which the claim's check (b) is judged; the
# sign() model's rise is shown.
# Tracking lost: diverged, or IAE above 10 x the run's at the paper scenario's Ts = 1 ms (same
# model).
# 2 models x 4 sample times x 1 trial of T = 10 s (one reference period), series stored.
# Expected runtime: a few seconds (compile included).
base: ../paper/exp1-controllers.yaml
description: >-
  GRNN-SMC on an exact-model plant (printed Coriolis, nominal friction with sign() Coulomb or
  no Coulomb term in plant and controller, no payload, no noise), one reference period at four
  sample times, series stored: eq. (24)'s L.
defaults:
  plant:
    coriolis: printed
    payload: {mass: 0.0, change: null}
    friction: {viscous_scale: 1.0, coulomb_scale: 1.0, coulomb_width: 0.0}
  timing: {T: 10.0}
sweep:
  name: study-exact-model
  variants: [grnn_smc]
  grid:
    timing.Ts: [0.004, 0.002, 0.001, 0.0005]   # [s]
  zip:
    plant.friction.coulomb_scale: [1.0, 0.0]
    controller.nominal.coulomb: [null, [0.0, 0.0]]   # null: eq. (4)'s f, as the plant
  replicates: 1
  store_series: true
  exclusion:
    reference: {timing.Ts: 0.001}
    factor: 10
