# Study: where does each verdict hold? The paper's unknowns as a space (issue 22).
# Both paper experiments (every variant: the non-adaptive SMC, GRNN-SMC and MLP-SMC of
# Table 1; GRNN-SMC with sat, tanh and sin(atan) of Table 2) at each point of a scrambled
# Sobol' design over the 20 unknowns declared in scararepro/data/unknowns.yaml (ranges and
# reasons in docs/model.md 7), paired on the point. No noise, one trial per variant and
# point: the unit of analysis is the design point.
# This reduced design (64 points x 6 variants = 384 trials) is what `make reproduce` runs
# (measured: README, "The paper's unknowns"). The full design extends it (a Sobol' prefix:
# its first 64 points are these, reused on resume):
#   scararepro sweep configs/studies/unknowns.yaml --design-n 1024
base: [../paper/exp1-controllers.yaml, ../paper/exp2-saturations.yaml]
description: >-
  Both paper experiments at each point of a quasi-random design over the paper's unknowns
  (gains, the "8"'s amplitude and period, T, Ts, friction, payload, observer sizes).
sweep:
  name: study-unknowns
  design:
    method: sobol
    n: 64
    seed: 22
    unknowns: packaged
    refine: {evaluations: 20, unknowns: 4}   # Nelder-Mead from the closest point (docs/model.md 7)
