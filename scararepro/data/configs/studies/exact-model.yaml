# Study: the Lyapunov function of the stability proof, eq. (24), along an exact-model trial
# (claim asymptotic-convergence, check (c); scararepro/data/claims.yaml).
# GRNN-SMC of Experiment 1 on a plant equal to the controller's model: printed Coriolis,
# nominal friction, no payload, no noise. The one remaining mismatch is the plant's smoothed
# Coulomb term (tanh(dq / 0.01 rad/s) against the controller's sign, docs/model.md 2.3).
# One trial of T = 10 s (one reference period), series stored for the report.
# Expected runtime: a few seconds (compile included).
base: ../paper/exp1-controllers.yaml
description: >-
  GRNN-SMC on an exact-model plant (printed Coriolis, nominal friction, no payload, no
  noise), one reference period, series stored: the trace of eq. (24)'s L.
defaults:
  plant:
    coriolis: printed
    payload: {mass: 0.0, change: null}
    friction: {viscous_scale: 1.0, coulomb_scale: 1.0}
  timing: {T: 10.0}
sweep:
  name: study-exact-model
  variants: [grnn_smc]
  replicates: 1
  store_series: true
