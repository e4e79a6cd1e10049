# Study: the chattering of GRNN-SMC when each joint's xi is set by a rule fixed in advance from
# eq. (31) (claim chattering, check (c); scararepro/data/claims.yaml; issue 21). Eq. (31)'s
# Delta_i = (eps_i b2 r_i - xi_i |b2 r_i|) / sqrt(1 + (b2 r_i)^2) <= 0 needs xi_i >= |eps_i|;
# the rule takes the smallest such xi_i for the measured mismatch: the largest
# |delta_i - delta_hat_i| of the paper scenario's GRNN-SMC run (Experiment 1, every stored
# sample after the first 10 s period; delta is eq. (15)'s true mismatch, stored in the series).
# The values below are that rule applied to Experiment 1 as the code computes it today; the
# claim rule recomputes them from the stored Experiment 1 and gives no verdict on this check
# when they differ by more than its tolerance (so they cannot drift silently).
# The paper scenario's scalar xi = 0.5 was calibrated on joint 1's chattering (docs/model.md 4);
# here neither joint is calibrated, so both are judged.
# 1 trial of T = 50 s (~2 s with the compiled engine).
base: ../paper/exp1-controllers.yaml
description: >-
  GRNN-SMC in the paper scenario with per-joint xi set by eq. (31) for the measured mismatch.
sweep:
  name: study-xi-rule
  variants: [grnn_smc]
  zip:
    controller.gains.xi: [[1.6312, 22.742]]   # max |delta_i - delta_hat_i|, t >= 10 s
  replicates: 1
