# The paper's claims beyond the three table claims of reference-values.yaml (issue 16).
#
# Each entry: `id`, `text` (quoted exactly from the paper, with its section), `rule` (how our
# numbers decide it), and `thresholds` (each with the value and its reason). The rules and
# thresholds were written down here BEFORE any result was looked at; scararepro.report.claims
# applies them as written. reference-values.yaml stays a byte-exact copy of the shared file,
# so these live in their own file. Read with scararepro.report.reference.load_claims().
claims:
  - id: asymptotic-convergence
    where: "Section 5 (Conclusions)"
    text: "The experiments showed that the trajectory followed by the manipulator can be controlled precisely by the use of the proposed method and, at the same time, guarantee the asymptotical convergence."
    rule: >-
      (a) per controller of Experiment 1 (paper scenario), the mean error norm ||e|| over the
      last reference period is at most `decay_ratio` times the one over the first period;
      (b) the Lyapunov function candidate L of eq. (24), with ideal weights phi* = 0 (docs/model.md, "The Lyapunov
      function of the stability proof"), computed from the stored series, decreases on
      average in the paper scenario: its mean over the last reference period is below its
      mean over the first, for GRNN-SMC and the non-adaptive SMC; (c) along the exact-model
      GRNN-SMC trial of the study `study-exact-model`, L never rises above its running
      minimum by more than `exact_rise_tol` times L(0).
    thresholds:
      period:
        value: 10.0
        unit: s
        reason: "one period of the paper scenario's Lissajous '8' (omega = 2 pi/10 and 2 pi/5 rad/s, configs/paper/*.yaml)"
      decay_ratio:
        value: 0.5
        unit: "1"
        reason: "'decays' must be more than the period-to-period spread: we ask the error to at least halve from the first period to the last"
      exact_rise_tol:
        value: 0.01
        unit: "1"
        reason: "the proof is in continuous time; a sampled loop (Ts = 1 ms, zero-order hold) may let L rise by a small amount; 1 % of L(0) is far below the decay the proof predicts"
  - id: robustness-payload
    where: "Section 4.3 (Results), last paragraph"
    text: "The good results obtained, despite the nonlinearities and uncertainties of the model, together with the variations in the dynamics of the robot, show the level of robustness of the proposed GRNN-SMC controller."
    rule: >-
      At a payload step (plant.payload.change), with the error norm ||e||: the level before
      the change is max ||e|| over the `window` before it; the peak is max ||e|| over the
      `window` after it, relative to that level; the recovery time is the last time after
      the change at which ||e|| exceeds (1 + `tolerance`) times the level, minus the change
      time (0 when it never does; a diverged trial never recovers). Paper scenario
      (Experiment 1, its stored series): (a) GRNN-SMC recovers within `max_recovery`;
      (b) GRNN-SMC recovers no later than the non-adaptive SMC; (c) GRNN-SMC's relative
      peak is no larger than the non-adaptive SMC's. Payload study `study-payload-change`
      (configs/studies/payload-change.yaml: random new mass and time, the three controllers
      on the same draws and seeds), from the per-trial envelope of ||e|| that each trial
      with a payload step stores (max ||e|| per 0.1 s bin from the change time,
      scararepro.results.records.payload_step; recovery times are resolved to 0.1 s, read
      at the end of the last bin above the band), over the judged draws, those whose
      change time leaves `settle` + `window` before it and `window` after it before T,
      paired on draw and replicate: (d) GRNN-SMC recovers within `max_recovery` in at
      least `min_share` of the judged trials; (e) GRNN-SMC's median recovery time is no
      larger than the non-adaptive SMC's; (f) GRNN-SMC's median relative peak is no
      larger than the non-adaptive SMC's. A check whose runs are absent fails as "not in
      our results".
    thresholds:
      window:
        value: 10.0
        unit: s
        reason: "one reference period, so the level before the change covers every pose of the '8'"
      tolerance:
        value: 0.2
        unit: "1"
        reason: "the error envelope repeats each period only approximately (the observer still adapts); 20 % above the level before the change counts as not yet recovered"
      max_recovery:
        value: 10.0
        unit: s
        reason: "'robust' read as: back to the level before the change within one reference period"
      settle:
        value: 10.0
        unit: s
        reason: "one reference period after the start, so that the start-up transient of the initial error (configs/paper, trajectory.initial_error) does not set the level before the change; the paper scenario's step at 25 s meets it"
      min_share:
        value: 0.9
        unit: "1"
        reason: "the claim is about robustness to the variations, so it should hold for nearly every drawn mass and time; one judged trial in ten may miss (the study draws new masses up to 3 kg, six times the scenario's 0.5 kg)"
  - id: observer-structure
    where: "Section 4.3 (Results), last paragraph"
    text: "Another interesting observation is that the selection of the neural net structure of the estimator can improve the accuracy of the proposed control."
    rule: >-
      In the study `study-observer-structure` (GRNN grid points x spread; MLP hidden width;
      the paper scenario with seeded noise, paired on seeds), for each observer (GRNN-SMC,
      MLP-SMC): the best structure (lowest mean IAE) has a lower IAE than the worst, by more
      than the equivalence margin of the sweep section (relative difference, scararepro.core.stats
      EQUIVALENCE_MARGIN) and beyond noise (paired t-test, Holm-corrected over that
      observer's pairs, p < `alpha`). Both observers -> reproduced, one -> partly.
    thresholds:
      alpha:
        value: 0.05
        unit: "1"
        reason: "the significance level of every other study (scararepro.report.sweep_section.ALPHA)"
  - id: chattering-high-frequency
    where: "Section 4.3 (Results), Experiment 2, and Section 3.2"
    text: "Both signals are polluted by the chattering effect, but in a percentage of about 10 with respect to the maximum value of the control signal, higher values are dangerous for the electromechanical systems."
    rule: >-
      High-frequency content of u measured as its total variation per second,
      tv_u{i}_per_s = sum |u_i[k+1] - u_i[k]| / duration (scararepro.core.metrics), over the
      saturation study `study-saturations` (paired on seeds and the other swept keys). For
      each joint i and each other saturation (sat, tanh): sin(atan)'s mean TV is lower, and
      the paired t-test (Holm over the three pairs of that joint) gives p < `alpha`.
      Four checks (2 joints x 2 saturations).
    thresholds:
      alpha:
        value: 0.05
        unit: "1"
        reason: "the significance level of every other study (scararepro.report.sweep_section.ALPHA)"
  - id: alternative-saturation
    where: "Section 5 (Conclusions)"
    text: "in the third case, it has an average error and can be used as an alternative of $\\text{tanh}(\\cdot)$ or $\\text{sat}(\\cdot)$ function as saturated control."
    rule: >-
      Over the saturation study `study-saturations`, paired on seeds and the other swept
      keys: sin(atan)'s IAE is equivalent to tanh's, and to sat's, by TOST on the per-pair
      relative difference IAE(sin_atan)/IAE(other) - 1 within +- the margin of
      scararepro.core.stats (EQUIVALENCE_MARGIN) at alpha = EQUIVALENCE_ALPHA: the rule of
      "similar accuracy" of the sweep section. Two checks (tanh, sat).
    thresholds: {}
