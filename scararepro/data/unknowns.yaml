# The quantities the paper leaves open (docs/model.md 3.9 and 7), each with the range we
# consider as consistent with the paper as the paper scenario's value, the config key it sets,
# and the reason for the range. Written before any result of the study that samples it
# (configs/studies/unknowns.yaml); a range is never narrowed or widened after a result.
# Read with scararepro.sweeps.unknowns.load_unknowns (one-line errors naming the key).
#
# Fields of an unknown:
#   key      dotted config path it sets (as `--set` would)
#   index    element(s) of a per-joint / tuple value it sets (every element of the key must
#            be set by some unknown of the design); absent: the whole value
#   low, high  the range (inclusive); scale: linear (default) or log (uniform in log)
#   integer  round to the nearest integer (an observer size)
#   step     round to a multiple of step (T: whole seconds, so that T/Ts is whole)
#   values   a discrete set instead of low/high, taken with equal probability
#   times    the value is [u * s for s in times] (after reciprocal)
#   reciprocal  u is replaced by 1/u before times (a period given as its frequencies)
#   unit, reason  what the number is in, and why the range is what it is
version: 1
unknowns:
  alpha_1:
    key: controller.gains.alpha
    index: 0
    low: 1.0
    high: 5.0
    scale: log
    unit: rad/s
    reason: >-
      sliding-surface bandwidth of joint 1 (eq. 13, r = de + alpha e); the paper gives none.
      Above 1 rad/s to remove the 0.05 rad initial error within a few seconds of a 50 s run;
      up to 5 rad/s, where condition (47), alpha (2 b1 - alpha^3) > 0, fails for b1 < 62.5:
      such points stay in the design (a user could have chosen them; (47) is sufficient, not
      necessary)
  alpha_2:
    key: controller.gains.alpha
    index: 1
    low: 1.0
    high: 5.0
    scale: log
    unit: rad/s
    reason: as alpha_1, joint 2 (the paper's alpha is per joint)
  b1:
    key: controller.gains.b1
    low: 25.0
    high: 100.0
    scale: log
    unit: rad/s^2
    reason: >-
      eq. (16) needs b1 above the mismatch bound delta_0 (about 14 rad/s^2 along the
      reference, docs/model.md 4) plus the uncancelled alpha r - alpha^2 e of eq. (14):
      from 1.8 to 7 times delta_0, around the scenario's 50 (3.5 delta_0)
  b2:
    key: controller.gains.b2
    low: 2.0
    high: 20.0
    scale: log
    unit: s/rad
    reason: >-
      slope inside the saturation, s(b2 r): a linear zone |r| < 1/b2 from 0.05 to 0.5 rad/s,
      the range of study-saturations (narrower is a relay, wider no sliding mode)
  xi_1:
    key: controller.gains.xi
    index: 0
    low: 0.1
    high: 2.0
    scale: log
    unit: rad/s^2
    reason: >-
      switching gain of joint 1 (eq. 13); eq. (31) needs xi >= |epsilon|, the observer's
      residual, unknown; from 1/5 to 4 times the scenario's 0.5 (the chattering claim's
      factor-of-two band and beyond)
  xi_2:
    key: controller.gains.xi
    index: 1
    low: 0.1
    high: 2.0
    scale: log
    unit: rad/s^2
    reason: as xi_1, joint 2 (the paper's xi is per joint)
  b3:
    key: controller.gains.b3
    low: 10.0
    high: 200.0
    scale: log
    unit: "1"
    reason: >-
      adaptation gain of eq. (29), the same for GRNN and MLP (docs/model.md 2.5); the range of
      study-controllers (10 to 200, around the scenario's 50): slower does not learn within
      one lap, faster drifts (study-weight-drift)
  b4:
    key: controller.gains.b4
    low: 0.1
    high: 2.0
    scale: log
    unit: "1"
    reason: >-
      adaptation gain of eq. (30); the range of study-controllers (0.1 to 2); smaller than b3
      because chi u is about 10 times larger than Psi (docs/model.md 4)
  amplitude_x:
    key: trajectory.amplitude
    index: 0
    low: 0.08
    high: 0.20
    unit: m
    reason: >-
      half-width of the tip's "8" (Figs. 4 and 9 draw it in x-y without a scale); centred at
      0.45 m the tip stays within 0.25-0.65 m of the base, inside the SR-800's reach
      (0.445 + 0.355 = 0.8 m) and away from the elbow singularity (|l1 - l2| = 0.09 m)
  amplitude_y:
    key: trajectory.amplitude
    index: 1
    low: 0.05
    high: 0.15
    unit: m
    reason: >-
      half-height of the "8" (y swings twice per lap); up to 0.15 m the path stays clear of
      the reach limits above for every amplitude_x of the range
  period:
    key: trajectory.omega
    low: 5.0
    high: 20.0
    scale: log
    reciprocal: true
    times: [6.283185307179586, 12.566370614359172]
    unit: s
    reason: >-
      time of one "8" (x at 1/period, y at twice that: omega = [2 pi, 4 pi] / period); the
      scenario's 10 s gives 5 laps in T = 50 s. 5 s is a brisk SCARA motion with 0.15 m
      amplitudes (about 0.2 m/s at the tip); 20 s leaves at least 1.5 laps in the shortest T
  T:
    key: timing.T
    low: 30.0
    high: 80.0
    step: 1.0
    unit: s
    reason: >-
      run length; 50 s is read off ITAE/IAE = 25 = T/2 (docs/model.md 3.8), which may instead
      be a printing artefact. Above 25 s so that the payload step at 25 s happens; 80 s at most
      (the figures' time axes are not printed). Whole seconds: T/Ts is whole for every Ts
  Ts:
    key: timing.Ts
    values: [0.0005, 0.001, 0.002]
    unit: s
    reason: >-
      control period; the paper gives none. 0.5, 1 and 2 ms are usual RTAI periods on its
      platform; RK4 at 2 ms is still inside its stability region for the plant's fastest
      time constant (about 7 ms, docs/model.md 4)
  viscous_scale:
    key: plant.friction.viscous_scale
    low: 1.0
    high: 1.5
    unit: "1"
    reason: >-
      true viscous friction over eq. (4)'s: a real arm's friction is never the identified one;
      from the identified value to 50 % above it (the scenario's 1.2)
  coulomb_scale:
    key: plant.friction.coulomb_scale
    low: 1.0
    high: 2.0
    unit: "1"
    reason: >-
      true Coulomb friction over eq. (4)'s f^; Coulomb friction is the least repeatable, up to
      twice the identified level (the scenario's 1.5)
  payload:
    key: plant.payload.mass
    low: 0.0
    high: 2.0
    unit: kg
    reason: >-
      tip payload before the step: the paper's delta is "due to mass variation of the payload"
      with no mass given; up to 2 kg (four times the scenario's 0.5 kg), a tool or a part
  payload_after:
    key: plant.payload.change.mass
    low: 0.0
    high: 3.0
    unit: kg
    reason: >-
      tip payload after the step at 25 s (the "variation"); independent of the mass before, so
      that both an increase and a decrease are in the space (the scenario doubles 0.5 to 1 kg)
  grnn_q_points:
    key: controller.grnn.points
    index: [0, 1]
    low: 2
    high: 4
    integer: true
    unit: neurons per angle
    reason: >-
      GRNN centres per joint angle (docs/model.md 2.4; the paper gives no neuron count); the
      scenario's 3; 4 per angle is 64 to 144 Psi neurons with the velocity points below, the
      most a 1 kHz loop on the paper's platform plausibly ran
  grnn_dq_points:
    key: controller.grnn.points
    index: [2, 3]
    low: 2
    high: 3
    integer: true
    unit: neurons per velocity
    reason: GRNN centres per joint velocity (the scenario's 2)
  mlp_hidden:
    key: controller.mlp.hidden
    low: 5
    high: 40
    integer: true
    scale: log
    unit: neurons
    reason: >-
      MLP width (docs/model.md 2.5; the paper gives none); the scenario's 20, from a quarter to
      twice that
