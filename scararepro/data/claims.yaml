# The registry of the paper's claims: every verdict of the report comes from an entry here.
#
# Each entry:
#   id, where          the claim and where the paper makes it;
#   text               quoted exactly from the paper (absent for the three table claims, whose
#                      text is in reference-values.yaml, a byte-exact copy of the shared file);
#   rule               how our numbers decide it: the checks, the unit of analysis, the data;
#   thresholds         each with its value, unit and the reason for it;
#   depends_on         the interpretations and choices the verdict inherits (docs/model.md);
#   registered         the date and commit at which the rule was first written here;
#   changes            every change of the rule (text, rule or a threshold value) after it was
#                      registered, with the date and the reason. tests/test_claims_registry.py
#                      compares each rule with the git history of this file and fails when a
#                      rule changed without an entry here.
#
# A check passes, fails, or is undecided (the data cannot tell: an interval across a margin,
# nothing to measure). Verdict: all pass -> reproduced; all fail -> not reproduced; all
# undecided -> inconclusive; passes with fails or undecided -> partly reproduced; fails with
# undecided and no pass -> not reproduced; no data -> not assessed. Margin decisions follow
# scararepro.core.conditions.practical_difference (90 % interval, report/decide.py).
# Verdicts are computed for the paper scenario only (scararepro.results.paper_scenario);
# a modified Experiment 1 or 2 is judged under its own name, never as the paper's.
# Read with scararepro.report.reference.load_claims(); applied by scararepro.report.registry.
claims:
  - id: table1-order
    where: "Section 4.2 (Results), Table 1"
    rule: >-
      IAE (lower is better) of the three controllers of Experiment 1, each pair by lower_by
      with `margin` on d = IAE(A) / IAE(B) - 1: (a) GRNN-SMC lower than MLP-SMC, (b) GRNN-SMC
      lower than the non-adaptive SMC, (c) MLP-SMC lower than the non-adaptive SMC. Unit of
      analysis: the replicate of study-controllers at the paper scenario's gains (b3 = 50,
      b4 = 0.5), which redraws the sensor noise and the MLP's initial weights, paired on
      seed; pairs where a member lost tracking (scararepro.core.exclusion) are excluded and
      counted. Without that study, Experiment 1 itself (one trial each, n = 1; a diverged
      trial counts as the largest error). Experiment 1's IAE are shown in either case.
      Tracking lost: study-controllers' own rule (docs/sweeps.md: diverged, or IAE above
      10 x the same controller's mean at the paper gains), counts per controller shown;
      the unit is the study's (the replicate pair, as its replicate design draws the
      initial error, start and friction; without a design the condition, n = 1:
      undecided).
    thresholds:
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional IAE rule of the studies (scararepro.core.stats.EQUIVALENCE_MARGIN): a smaller relative difference is no practical difference"
    depends_on:
      - "the MLP's feature scaling (controller.mlp.feature_scaling: sqrt_width, docs/model.md 2.5)"
      - "equal adaptation gains b3, b4 for the GRNN and the MLP (the paper gives neither network's gains)"
      - "the GRNN's grid of centres and spread, and the MLP's width (the paper specifies neither network, docs/model.md 6)"
      - "the replicate design of study-controllers (initial error +-0.05 rad, start on the '8', friction 1.1-1.3 / 1.3-1.7 x nominal) that makes the replicate pair the unit"
      - "the tracking-lost rule: 10 x the same controller's mean IAE at the paper gains (docs/sweeps.md)"
      - "the sample time Ts = 1 ms and T = 50 s of the paper scenario (the paper gives neither, docs/model.md 3.9)"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 21: the rule lived in code (report/claims.py) and gave verdicts there since issue 2; moved here, with a margin and study-controllers' replicates as the unit instead of one run each"
      - date: "2026-12-18"
        reason: "issue 20 (points 1, 2): the tracking-lost rule is study-controllers' own (with the IAE multiple of its reference point, not divergence only), with the counts per controller beside the verdict; the unit is the one the study states (its new replicate design makes the replicate pair legitimate; noise-only replicates give the condition, n = 1)"
  - id: table1-itae-order
    where: "Section 4.2 (Results), Table 1"
    text: "These indicators are applied on the proposed controllers based on using only $\\sin(\\text{tg}^{-1}(\\cdot))$ function, where the indicators show that the GRNN-SMC controller gets the smallest error as a result"
    rule: >-
      As table1-order, on ITAE instead of IAE (the paper's "the indicators" are IAE and
      ITAE): (a) GRNN-SMC lower than MLP-SMC, (b) GRNN-SMC lower than the non-adaptive SMC,
      (c) MLP-SMC lower than the non-adaptive SMC, by lower_by with `margin`, unit the
      replicate of study-controllers at the paper gains (else Experiment 1, n = 1).
      Tracking lost and unit as table1-order (the trial's IAE decides whether it lost
      tracking).
    thresholds:
      margin:
        value: 0.05
        unit: "1"
        reason: "as table1-order"
    depends_on:
      - "the MLP's feature scaling (sqrt_width, docs/model.md 2.5) and equal b3, b4"
      - "our run length T = 50 s (ITAE weights late errors by t; the paper gives no T, docs/model.md 3.9)"
      - "the replicate design of study-controllers and its tracking-lost rule (as table1-order)"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 20 (points 1, 2): as table1-order, the study's own tracking-lost rule and unit"
  - id: table2-similar
    where: "Section 4.3 (Results), Table 2"
    rule: >-
      (a) tanh and sin(atan) give similar IAE: d = IAE(sin_atan) / IAE(tanh) - 1 within
      +-`margin_similar` (within: 90 % interval inside the margin), unit the condition of
      study-saturations at the paper's b2 = 5 (its payload masses; replicates differ by noise
      only, so each condition is one mean over its replicates; conditions with lost tracking
      are excluded and counted); without the study, Experiment 2 (n = 1). (b) sat gives the
      largest IAE at equal gains: on the same conditions, both IAE(tanh) and IAE(sin_atan) are
      lower than IAE(sat) by more than `margin` (lower_by; without the study, Experiment 2,
      n = 1). (c) sat gives the largest IAE when each saturation runs at its own best gain:
      per payload mass of study-saturations (the unit), each saturation's lowest
      condition-mean IAE over the swept b2 (the tuning rule: best of the grid, fixed before
      the run), and both others lower than sat's by more than `margin` (lower_by). "sin(atan)
      has an average error" is shown (between the two others or not), not decided.
      Tracking lost: study-saturations' own rule (diverged, or IAE above 10 x the same
      saturation's mean at b2 = 5, payload 0.5 kg), computed on the whole study, counts
      per saturation shown.
      (d) sat gives the largest IAE at matched knees (study-saturation-knees: each
      saturation at the b2 that puts its knee, the |x| where s reaches 90 % of its
      bound, at the same |r| as sat's at b2 = 2, 5, 10; unit the replicate pair on seed
      within a knee, its replicate design drawing initial error, start and friction):
      tanh and sin(atan) lower than sat by more than `margin` (lower_by); a saturation
      that lost tracking in more trials than sat (Fisher's exact test, p < 0.05, unit
      the trial) fails, as a lost trial's error is the largest. In (c), a b2 where some
      trial lost tracking is not a candidate best gain.
    thresholds:
      margin_similar:
        value: 0.05
        unit: "1"
        reason: "the smallest 5 %-step margin that holds the paper's own tanh / sin(atan) pair of Table 2 (reference-values.yaml), which the paper calls similar; the 10 % used before was looser than the paper's own data needs"
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional IAE rule (scararepro.core.stats.EQUIVALENCE_MARGIN)"
    depends_on:
      - "equal gains b1, b2, xi for the three saturations at equal gains (check b): sat >= tanh >= sin(atan) pointwise, so sat applies the strongest correction (docs/model.md 6)"
      - "the b2 grid of study-saturations as the tuning rule of check (c)"
      - "our plant without the SR-800's unmodelled hardware (docs/model.md 6.1)"
      - "the knee of a saturation read as the |x| where s(x) reaches 90 % of its bound, and the three knee levels of configs/studies/saturation-knees.yaml (check d)"
      - "the tracking-lost rule: 10 x the study's reference point's mean IAE (docs/sweeps.md)"
      - "the replicate designs of study-saturations and study-saturation-knees (initial error, start on the '8', friction ranges)"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 21: the rule lived in code (report/claims.py, 10 % threshold) since issue 2; moved here with the paper-derived 5 % margin, condition units, and each saturation at its own best gain"
      - date: "2026-12-18"
        reason: "issue 20 (point 2): the claims applied the tracking-lost rule without the reference-point IAE multiple; now study-saturations' own rule, on the whole table, with counts"
      - date: "2026-12-18"
        reason: "issue 21 (point 1): saturations compared also at matched knees (check (d), study-saturation-knees), besides equal gains (b) and each at its own best gain (c); (c) no longer picks a gain at which trials lost tracking (its mean was over the lucky survivors). Written after a pilot run of the knees study (sat worst at the two lower knees; sin(atan) lost tracking in 10 of 10 replicates at the highest), so not blind to it: the lost-tracking clause follows table1's 'a diverged trial counts as the largest error'"
  - id: chattering
    where: "Section 4.3 (Results), Experiment 2"
    rule: >-
      For each GRNN-SMC trial of Experiments 1 and 2 and each joint i, chatter_pct_u_i (the
      99th percentile of |u_i - moving average of u_i| after metrics.chatter_skip, as % of
      max |u_i|, docs/model.md 1) lies in [`low`, `high`] %. Joint `calibrated_joint` is not
      judged (its values are shown): xi = 0.5 was chosen so that this joint shows about 10 %
      (docs/model.md 4), so it cannot test the claim; the other joint decides (undecided when
      only the calibrated joint was measured).
      (c) Per-joint xi set by a rule fixed in advance from eq. (31) (Delta_i <= 0 needs
      xi_i >= |eps_i|): the smallest xi_i for the measured mismatch, max |delta_i -
      delta_hat_i| of Experiment 1's GRNN-SMC after the first `period`; study-xi-rule
      runs Experiment 1's GRNN-SMC with it, and both joints' chatter_pct_u_i must lie in
      [`low`, `high`] % (neither joint is calibrated there). Undecided when the study's
      xi differs from the rule recomputed on the stored Experiment 1 by more than
      `xi_tol` (relative), fails when the run lost tracking (its study's rule).
    thresholds:
      period:
        value: 10.0
        unit: s
        reason: "the first reference period is the observer's learning transient from zero weights (as mismatch-estimation)"
      xi_tol:
        value: 0.02
        unit: "1"
        reason: "the study's xi is the rule's value rounded to 5 significant digits; 2 % allows the rounding and nothing a code change could move"
      low:
        value: 5.0
        unit: "%"
        reason: "'about 10' read as within a factor of two"
      high:
        value: 20.0
        unit: "%"
        reason: "'about 10' read as within a factor of two"
      calibrated_joint:
        value: 1
        unit: "joint"
        reason: "the scalar xi of the paper scenario was set for joint 1's chattering (docs/model.md 4), a circular check"
    depends_on:
      - "one scalar xi for both joints (the paper's xi is per joint; ours is chosen for joint 1)"
      - "our chattering index (docs/model.md 1); the paper reads 'about 10' off a figure"
      - "the sample time Ts = 1 ms (the chattering index depends on it) and metrics.chatter_window / chatter_skip"
      - "per-joint xi by eq. (31) for check (c): eps read as delta - delta_hat (the observer's residual, eq. (15)), its maximum after the first period of Experiment 1 (configs/studies/xi-rule.yaml)"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 21: the rule lived in code (report/claims.py) since issue 2; moved here; joint 1 (calibrated) is no longer judged, so its pass no longer counts"
      - date: "2026-12-18"
        reason: "issue 21 (point 1): the joint-2 failure came from one scalar xi for both joints while the paper's xi is per joint; check (c) sets each joint's xi by a rule fixed from eq. (31) for the measured mismatch and then measures chattering on both joints. Written after one pilot run with that xi (chattering 29 % and 42 %), said here"
  - id: asymptotic-convergence
    where: "Section 5 (Conclusions)"
    text: "The experiments showed that the trajectory followed by the manipulator can be controlled precisely by the use of the proposed method and, at the same time, guarantee the asymptotical convergence."
    rule: >-
      The proposed method (GRNN-SMC) only. (a) Paper scenario (Experiment 1): the mean error
      norm ||e|| over the last reference `period` is at most `decay_ratio` times the one over
      the first. (b) Exact model (study-exact-model: the plant is the controller's model with
      its own sign() Coulomb term, no payload, no noise, so delta = 0 and the ideal weights
      are 0: eq. (24) is computed exactly): V = L - 2/b2 (L without its constant floor 2/b2,
      docs/model.md, 'The Lyapunov function'), and the largest rise of V above its running
      minimum, relative to
      V(0). At the finest sample time of the study, a rise of at most `rise_tol` passes; a
      larger rise that shrinks with the sample time (finest / coarsest at most `shrink_ratio`)
      is undecided (a sampling effect that would vanish as Ts -> 0, not resolved at this Ts);
      otherwise it fails. (c) Convergence or ultimate boundedness (study-long-run: the paper
      scenario for T = 200 s): the mean ||e|| over the last period is at most `decay_ratio`
      times the one over the period ending at `late_end` (the paper run's last period): it
      keeps falling (passes), else it levels off at a floor (fails: ultimately bounded).
      Runs that lost tracking under their study's own rule (exact-model: diverged, or
      IAE above 10 x the run's at Ts = 1 ms; long-run: diverged) leave (b) or fail (c),
      counts shown.
      Check (b) is judged on the Coulomb-free exact model of study-exact-model
      (plant.friction.coulomb_scale 0 and controller.nominal.coulomb [0, 0]: no
      discontinuity at velocity reversals in either); the sign() exact model's rises are
      shown, not decided (without Coulomb-free runs stored, the sign() model decides and
      the check says so).
    thresholds:
      period:
        value: 10.0
        unit: s
        reason: "one period of the paper scenario's Lissajous '8' (omega = 2 pi/10 and 2 pi/5 rad/s, configs/paper/*.yaml)"
      decay_ratio:
        value: 0.5
        unit: "1"
        reason: "'decays' must be more than the period-to-period spread: we ask the error to at least halve"
      rise_tol:
        value: 0.01
        unit: "1"
        reason: "the proof is in continuous time; a sampled loop may let V rise a little; 1 % of V(0) (without the floor) is far below the decay the proof predicts"
      shrink_ratio:
        value: 0.5
        unit: "1"
        reason: "a discretisation effect halves at least when Ts falls eightfold (the study's 4 ms to 0.5 ms)"
      late_end:
        value: 50.0
        unit: s
        reason: "the end of the paper scenario's run (timing.T of configs/paper)"
    depends_on:
      - "the Lyapunov candidate L of eq. (24) as computed from the series (docs/model.md, 'The Lyapunov function of the stability proof')"
      - "the sample time Ts = 1 ms of the paper scenario (the paper gives none, docs/model.md 3.9) and the exact-model study's Ts sweep"
      - "the Coulomb-free exact model for check (b) (plant.friction.coulomb_scale 0, controller.nominal.coulomb [0, 0]); the sign() model is shown only"
      - "T = 200 s for the long run (configs/studies/long-run.yaml) and the period ending at 50 s as its reference"
    registered: {date: "2026-12-15", commit: c3fd8752de762850edc929401223a66ae2dff6bd}
    changes:
      - date: "2026-12-15"
        commit: 121a12babfd20eaea0ec2c13670cbf152c455c32
        reason: "rule (b) names the ideal weights phi* = 0 it uses (wording; the computation was the same)"
      - date: "2026-12-18"
        reason: "issue 21, after the first verdicts: the old rule asked the non-adaptive SMC to converge (the paper claims it for the proposed method), compared L with phi* = 0 for a learning observer (which must grow), judged an exact model whose tanh Coulomb term differs from the controller's sign() at every velocity reversal, and took 1 % of L(0), which holds the constant floor 2/b2. Now: GRNN-SMC only, V = L - 2/b2 on an exact sign() model with a sample-time sweep, and a 200 s run for convergence against ultimate boundedness"
      - date: "2026-12-18"
        reason: "wording only: a section reference of docs/model.md corrected, before any verdict under the rule of issue 21"
      - date: "2026-12-18"
        reason: "issue 20 (point 2): the exact-model and long-run runs are judged lost by their study's own rule (status only before)"
      - date: "2026-12-18"
        reason: "issue 21 (point 1): (b) on a Coulomb-free exact model (controller.nominal.coulomb, an existing option; the plant's coulomb_scale 0), since 99.7 % of L's rises on the sign() model sit at velocity reversals; the sign() model is shown"
  - id: robustness-payload
    where: "Section 4.3 (Results), last paragraph"
    text: "The good results obtained, despite the nonlinearities and uncertainties of the model, together with the variations in the dynamics of the robot, show the level of robustness of the proposed GRNN-SMC controller."
    rule: >-
      Against twin runs without the change (study-payload-twins: per draw, the payload changes
      at a drawn time to 40 kg, to 1.0 kg (the paper scenario's +0.5 kg step), or to its own
      0.5 kg (the twin: no change), with the same noise seed). Per draw (the unit of analysis)
      and controller, the extra IAE of a change is IAE(change) - IAE(twin), and
      d = extra(GRNN-SMC) / extra(non-adaptive SMC) - 1. (a) At the large change, GRNN-SMC's
      extra IAE is lower than the non-adaptive SMC's by more than `margin` (lower_by over the
      draws). (b) The same at the paper scenario's step, except that it is undecided when both
      controllers' mean extra IAE is below `floor` times their twin's IAE (the step is too
      small to test robustness). Pairs where a member lost tracking are excluded and counted;
      a controller that loses tracking under a change in more draws than the other fails that
      check. Recovery is shown, not decided.
      Tracking lost: the study's own rule (diverged, or IAE above 10 x the twin's of the
      same controller and draw); each check says how many draws it left out and why.
      (c) A constant payload over a range, with the non-adaptive SMC as well as GRNN-SMC
      (study-payload-range: 0.5, 5, 20, 40 kg, no mid-run step; replicate design drawing
      initial error, start and friction): per replicate and heavier mass (the unit), the
      extra IAE over the same replicate at 0.5 kg, d = extra(GRNN-SMC) / extra(non-
      adaptive SMC) - 1; GRNN-SMC's lower by more than `margin` (lower_by); losing
      tracking at the heavier masses in more trials than the SMC (Fisher's exact test, p
      < 0.05) fails.
    thresholds:
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional IAE rule (scararepro.core.stats.EQUIVALENCE_MARGIN), applied to the absolute extra IAE of the change"
      floor:
        value: 0.01
        unit: "1"
        reason: "an extra IAE below 1 % of the run's IAE is within what the noise draws change; such a step tests nothing"
    depends_on:
      - "the payload interpretation: a mid-run step of the tip mass is our reading; the paper mentions the payload only in Sec. 3.3 ('mass variation of the payload')"
      - "the size of the large change (40 kg, sized to matter against the mismatch the observer learns; configs/studies/payload-twins.yaml)"
      - "the constant masses of configs/studies/payload-range.yaml (0.5-40 kg) for check (c)"
      - "the tracking-lost rule with the twin (or the 0.5 kg replicate) as reference point (docs/sweeps.md)"
    registered: {date: "2026-12-15", commit: c3fd8752de762850edc929401223a66ae2dff6bd}
    changes:
      - date: "2026-12-18"
        commit: f668998a4128d603b5051a6f4676d282dca1febf
        reason: "checks (d)-(f) on study-payload-change added, with thresholds settle and min_share"
      - date: "2026-12-18"
        reason: "issue 21, after the first verdicts: the old rule could not fail. The +0.5 kg step is about 1/50 of the mismatch the observer learns; four of six checks were recovery times that are 0 whenever ||e|| never leaves the band, and the other two compared the error after the step with before it while GRNN's error still falls each period, so all six passed with no step at all. Now: twin runs without the change, a change sized to matter, the absolute extra IAE decisive"
      - date: "2026-12-18"
        reason: "issue 20 (point 2): lost tracking now the study's own rule (the twin as reference point, with the IAE multiple), and the draws left out are counted in each check"
      - date: "2026-12-18"
        reason: "issue 21 (point 1): a constant-payload range with the SMC as well as the GRNN (check (c), study-payload-range), so that robustness does not rest on the mid-run step interpretation alone"
  - id: observer-structure
    where: "Section 4.3 (Results), last paragraph"
    text: "Another interesting observation is that the selection of the neural net structure of the estimator can improve the accuracy of the proposed control."
    rule: >-
      In study-observer-structure (GRNN grid points x spread; MLP hidden width; the paper
      scenario for T = 50 s with seeded noise and a constant payload), for each observer
      (GRNN-SMC, MLP-SMC): the best structure (lowest mean IAE) has a lower IAE than the paper
      scenario's structure (the study's point 3) by more than `margin` (lower_by on
      d = IAE(best) / IAE(paper structure) - 1 per replicate pair; unit: the replicate, which
      redraws the noise and, for the MLP, its initial weights; pairs with lost tracking
      excluded and counted). When the paper structure is itself the best, that observer's
      check fails (no selection improved on it). Both observers -> reproduced, one -> partly.
      The reading "choosing GRNN over MLP" is table1-order's question, not judged here.
      Tracking lost: the study's own rule (diverged, or IAE above 10 x the same
      observer's mean at the paper structure), counts per observer shown; unit the
      study's (the replicate pair, its replicate design drawing the initial error, start
      and friction).
    thresholds:
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional IAE rule (scararepro.core.stats.EQUIVALENCE_MARGIN)"
    depends_on:
      - "the five structures of configs/studies/observer-structure.yaml (the paper names none)"
      - "the MLP's feature scaling (sqrt_width, docs/model.md 2.5)"
      - "the replicate design of study-observer-structure (initial error, start on the '8', friction) and its tracking-lost rule (10 x the paper structure's mean IAE)"
      - "the best structure chosen on the same data it is tested on (no held-out replicates)"
    registered: {date: "2026-12-15", commit: c3fd8752de762850edc929401223a66ae2dff6bd}
    changes:
      - date: "2026-12-18"
        reason: "issue 21, after the first verdicts: best against worst structure is nearly a tautology (any structure change moves the IAE) and the 10 s runs ranked early learning only; now the best against the paper scenario's structure, over the full 50 s, with a margin instead of a Holm p-value"
      - date: "2026-12-18"
        reason: "issue 20 (points 1, 2): the study's own tracking-lost rule with its reference multiple, and the replicate pair made legitimate by the study's new replicate design (noise-only replicates before)"
  - id: chattering-high-frequency
    where: "Abstract; Section 1 (Introduction)"
    text: "Using this characteristic, the transition between states is smoother, with similar accuracy to $\\tanh(\\cdot)$."
    rule: >-
      Smoothness of the command where the saturations differ, at large |b2 r|: in
      study-smoothness (GRNN-SMC, the three saturations, 9 conditions of b2 x initial error,
      no noise, a +10 kg payload step at 5 s), the total variation per second of u (summed over
      both joints) in the initial transient [0, `window`] s and after the step
      [t_step, t_step + `window`] s. Unit: the condition. For each window and each other
      saturation (tanh, sat): sin(atan)'s total variation is lower by more than `margin`
      (lower_by on d = TV(sin_atan) / TV(other) - 1 over the conditions). Four checks.
      Tracking lost: the study's own rule (diverged, or IAE above 10 x the same
      saturation's at b2 = 5, same initial error); each check says how many conditions
      it left out.
    thresholds:
      window:
        value: 1.0
        unit: s
        reason: "the transient after a large error: ||b2 r|| is far above 1 for a fraction of a second at these gains, and by 1 s the saturations again share xi sign(r) and unit slope"
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional rule (scararepro.core.stats.EQUIVALENCE_MARGIN)"
    depends_on:
      - "total variation of u as the measure of 'smoother' (docs/model.md 1)"
      - "equal gains for the three saturations; the +10 kg step and the initial errors of configs/studies/smoothness.yaml"
      - "the tracking-lost rule of study-smoothness (10 x the same saturation's IAE at b2 = 5)"
    registered: {date: "2026-12-15", commit: c3fd8752de762850edc929401223a66ae2dff6bd}
    changes:
      - date: "2026-12-18"
        reason: "issue 21, after the first verdicts: the old rule quoted the 'about 10 %' sentence (that is the claim 'chattering') while testing 'smoother'; it had no margin and flipped with the lost-tracking trials (p < 1e-23 for an effect under 1 %). Over a tracking run the three saturations share xi sign(r) and unit slope at 0, so the whole-run total variation cannot tell them apart; now the quoted 'smoother' sentence, measured in the initial transient and after a step, at the condition level, with a margin"
      - date: "2026-12-18"
        reason: "issue 20 (point 2): lost tracking now the study's own rule with its reference multiple (it was status only), and each check counts the conditions it left out"
  - id: alternative-saturation
    where: "Section 5 (Conclusions)"
    text: "in the third case, it has an average error and can be used as an alternative of $\\text{tanh}(\\cdot)$ or $\\text{sat}(\\cdot)$ function as saturated control."
    rule: >-
      Over study-saturations, unit the condition (b2 x payload; replicates differ by noise
      only, so each condition is one mean per saturation over its kept trials): (a), (b)
      sin(atan)'s IAE is similar to tanh's and to sat's: d = IAE(sin_atan) / IAE(other) - 1
      within +-`margin` (within, 90 % interval = TOST at alpha 0.05); conditions where a
      trial of either lost tracking (scararepro.core.exclusion) leave the comparison and are
      listed with their counts. (c) Lost tracking: sin(atan) lost tracking in no more trials
      than tanh nor than sat (the counts, with Fisher's exact test shown); an alternative that
      loses the arm more often is not one; undecided when no trial of any lost tracking.
      The tracking-lost rule is the study's own (diverged, or IAE above 10 x the same
      saturation's mean at b2 = 5, payload 0.5 kg), counts per saturation shown.
    thresholds:
      margin:
        value: 0.10
        unit: "1"
        reason: "the smallest 5 %-step margin that holds the paper's own data: Table 2 (reference-values.yaml) has sin(atan) against sat at about -8 %, which the paper calls similar; the 5 % used before was stricter than the paper"
    depends_on:
      - "equal gains for the three saturations, over the b2 grid of study-saturations"
      - "the tracking-lost rule (scararepro.core.exclusion: diverged, or IAE above 10 x the reference)"
      - "the replicate design of study-saturations (initial error, start on the '8', friction ranges)"
    registered: {date: "2026-12-15", commit: c3fd8752de762850edc929401223a66ae2dff6bd}
    changes:
      - date: "2026-12-18"
        reason: "issue 21 / issue 20, after the first verdicts: the TOST ran over 382 noise-only replicate pairs (pseudo-replication) and dropped the pairs that lost tracking; now the condition is the unit, lost tracking is counted as its own check, and the margin is the paper's own (10 %) rather than 5 %"
      - date: "2026-12-18"
        reason: "issue 20 (point 2): check (c) and the exclusions counted only divergence and non-finite IAE; now the study's own rule with its reference multiple, as the study's tables"
  - id: weight-drift
    where: "Section 1 (Introduction)"
    text: "Also, this bounded function can prevent neural parameters from drifting due to control errors from values outside the saturation's maximum value. These problems sometimes are occasioned by communication errors between the robot's control unit and the PC. Being this last consideration the main novelty of this work."
    rule: >-
      In study-weight-drift (GRNN-SMC with sin(atan); adaptation laws (29)-(30) driven by the
      bounded sin(atan(b2 r)) or, as the control the claim needs, by the unbounded b2 r;
      stale measurements or commands at two fault rates), unit the replicate (a draw of the
      fault times and the noise), paired on seed within each condition. (a) The peak weight
      norm (w_norm_a_max + w_norm_b_max) of the bounded signal is lower than the unbounded
      one's by more than `margin` (lower_by over the pairs where both kept tracking). (b) The
      bounded signal loses tracking in fewer trials than the unbounded one: fewer beyond
      chance (Fisher's exact test, p < 0.05) passes, more or as many fails, fewer by chance
      alone is undecided, and none in either is undecided (no drift to prevent).
      The communication-faults study's divergence counts per saturation are shown.
      Tracking lost: the study's own rule (diverged, or IAE above 10 x the fault-free
      trial's, rate 0, of the same signal and target); the fault-free rows are the
      reference, not the claim's data (checks (a), (b) use the faulty rates only). Unit:
      the study's (the replicate pair: its replicate design draws the initial error,
      start and friction besides the fault times).
    thresholds:
      margin:
        value: 0.10
        unit: "1"
        reason: "a drift prevented must be a visible difference in the weights: 10 % of the peak norm; smaller differences are no practical difference"
    depends_on:
      - "the fault model: stale measurements or held commands for 20 samples (docs/model.md 2.7)"
      - "the unbounded adaptation signal b2 r as the control (controller.adaptation_signal: linear, docs/model.md 2.2)"
      - "the replicate design of study-weight-drift and its fault-free reference point (rate 0) for the tracking-lost rule"
      - "sin(atan) as the saturation of the bounded signal (the paper's proposal); sat and tanh are in study-communication-faults, shown"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 20 (points 1, 2): study-weight-drift gained a fault-free rate 0 as the reference point of the one tracking-lost rule, and a replicate design; (b) now counts trials lost under that rule, on the faulty rates only"
      - date: "2026-12-18"
        reason: "issue 20 (point 4: no directional rule without an effect size): (b) passed on any smaller count, e.g. 9/20 against 10/20 (Fisher p = 1) on the full reproduction; now fewer must be beyond chance (p < 0.05), fewer by chance alone is undecided"
  - id: mismatch-estimation
    where: "Section 1 (Introduction)"
    text: "This observation technique can obtain good estimations of the dynamical differences to reduce the control error."
    rule: >-
      The simulation knows the true mismatch delta of eq. (15) (stored in the series beside
      its estimate delta_hat, scararepro.core.mismatch.delta_along_run). For GRNN-SMC in the
      paper scenario (Experiment 1), after the first `period`, per joint i: the normalised
      error NE_i = rms(delta_hat_i - delta_i) / rms(delta_i). A joint passes when
      NE_i <= `ne_max`, fails above it, and is undecided when rms(delta_i) < `delta_floor`
      (nothing to estimate). The correlation of delta_hat_i with delta_i, and MLP-SMC's
      numbers, are shown, not decided.
    thresholds:
      period:
        value: 10.0
        unit: s
        reason: "the first reference period is the observer's learning transient from zero weights"
      ne_max:
        value: 0.5
        unit: "1"
        reason: "'good estimations': the estimate removes at least three quarters of the mismatch's power (NE^2 <= 0.25); NE = 1 is no better than delta_hat = 0"
      delta_floor:
        value: 0.001
        unit: "rad/s^2"
        reason: "below it the mismatch is numerical noise (an exact model has delta = 0)"
    depends_on:
      - "delta as the rigid plant's acceleration mismatch at the sampled state and command (docs/model.md 2.1); the hardware options' dynamics are not in it"
      - "where delta_hat enters the law (u = ... - M^ delta_hat, docs/model.md 2.1)"
      - "Experiment 1's paper scenario (payload step at 25 s, friction 1.2 / 1.5 x nominal) as the mismatch to estimate"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
  - id: initial-error-maximum
    where: "Section 4.3 (Results), Figure 10"
    text: "Figure 10 shows the reference (dashed line) and trajectory followed (solid line), being the maximum error during the initial time."
    rule: >-
      Not calibrated to the claim: study-initial-error runs Experiment 2 from q(0) = q_ref(0),
      dq(0) = dq_ref(0) (no configured initial error). For each saturation (unit: the trial),
      the maximum of ||e|| over [0, `initial_time`] is larger than the maximum after it by
      more than `margin` (passes), smaller by more than `margin` (fails), or within the margin
      (undecided: no distinct maximum). Experiment 2 as configured starts with an error, which
      makes the claim true by construction: its numbers are shown, not decided.
      A run that lost tracking (the study's rule: diverged or IAE not finite; no swept
      axis, so no reference point) fails its check.
    thresholds:
      initial_time:
        value: 5.0
        unit: s
        reason: "the first tenth of the 50 s run, half a reference period"
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional rule (scararepro.core.stats.EQUIVALENCE_MARGIN)"
    depends_on:
      - "'the initial time' read as the first 5 s"
      - "the observer starting from zero weights (docs/model.md 2.4)"
      - "Experiment 2's gains and saturations (three trials, one each)"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 20 (point 2): lost tracking by the study's stated rule instead of status ok alone (the same here: the study has no reference point; said in the rule)"
  - id: error-distributions
    where: "Sections 4.2 and 4.3 (Results), Figures 8 and 13"
    text: "Figure 8 presents the distribution of the errors obtained along with the experiment."
    rule: >-
      The paper shows the distributions without a sentence on them; we read Figs. 8 and 13 as
      showing what Tables 1 and 2 say. Statistic: the 95th percentile of ||e|| in a reference
      `period`; unit: the period after the first (periods 2-5 of the 50 s run; the first holds
      the initial transient). (a) Fig. 8: GRNN-SMC's is lower than the non-adaptive SMC's by
      more than `margin` (lower_by, Experiment 1). (b), (c) Fig. 13: sin(atan)'s is similar to
      tanh's and to sat's within +-`margin_similar` (within, Experiment 2).
    thresholds:
      period:
        value: 10.0
        unit: s
        reason: "one reference period"
      margin:
        value: 0.05
        unit: "1"
        reason: "the margin of every directional rule (scararepro.core.stats.EQUIVALENCE_MARGIN)"
      margin_similar:
        value: 0.10
        unit: "1"
        reason: "as alternative-saturation: the paper's own Table 2 spread, which it calls similar"
    depends_on:
      - "our reading of Figs. 8 and 13 as the tables' statements; the paper states no claim on them"
      - "the 95th percentile of ||e|| per period as the width of the distribution"
      - "one run per controller / saturation (Experiments 1 and 2), the unit being its periods"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
  - id: low-pass-filter
    where: "Section 4.2 (Results), Figure 7"
    text: "This phenomenon can be reduced using a low pass filter previous to the electromechanical actuator."
    rule: >-
      study-low-pass: GRNN-SMC of Experiment 1 with a first-order low-pass between the command
      and the arm (plant.actuator.bandwidth, docs/model.md 2.3b) at several cut-offs, and
      without. The chattering index (metrics.chatter_pct, larger joint) of the torque that
      reaches the arm (the command through the same first-order filter) against the unfiltered
      run's command. Passes when some cut-off lowers it by more than `chatter_margin`
      (relative) at an IAE at most `iae_cost` above the unfiltered run's; fails otherwise;
      undecided when the unfiltered chattering index is below `chatter_floor` (nothing to
      reduce).
      Tracking lost: the study's own rule (diverged, or IAE above 10 x the unfiltered
      run's); a lost cut-off counts as not lowering it.
    thresholds:
      chatter_margin:
        value: 0.2
        unit: "1"
        reason: "'reduced' must be visible on the index: a fifth of it"
      iae_cost:
        value: 0.1
        unit: "1"
        reason: "a filter that costs more than 10 % of the tracking accuracy is not a remedy for chattering"
      chatter_floor:
        value: 1.0
        unit: "%"
        reason: "below 1 % of max |u| there is no chattering to reduce"
    depends_on:
      - "the low-pass filter as the drive's first-order lag (plant.actuator.bandwidth); the paper gives no filter"
      - "our chattering index (docs/model.md 1)"
      - "the cut-offs 100, 50, 20 Hz of configs/studies/low-pass.yaml and the tracking-lost rule with the unfiltered run as reference"
    registered: {date: "2026-12-18", commit: 491ca203ce92a6c27132773bca03e1492810f86c}
    changes:
      - date: "2026-12-18"
        reason: "issue 20 (point 2): lost tracking now the study's own rule with the unfiltered run as reference point (status only before)"
