# Experiment 2 (Table 2, Figs. 9-13): GRNN-SMC with sat, tanh and sin(atan).
# The shared scenario (trajectory, plant mismatch, gains, timing) is identical in both paper
# configs and is explained value by value in docs/model.md, section "The paper scenario".
# Every trial uses the same gains: only the field named in each trial differs.
experiment: exp2-saturations
description: "Experiment 2 (Table 2, Figs. 9-13): GRNN-SMC with sat, tanh and sin(atan)."
defaults:
  trajectory:
    space: cartesian            # Lissajous "8" of the tip, joints by inverse kinematics
    centre: [0.45, 0.0]         # [m]
    amplitude: [0.15, 0.10]     # [m]
    omega: [0.6283185307179586, 1.2566370614359172]   # [rad/s] 2*pi/10 and 2*pi/5: a 10 s "8"
    phase: [0.0, 0.0]
    elbow: up
    link_lengths: [0.445, 0.355]  # [m] SR-800 arm lengths (assumed, manufacturer data)
    initial_error: [0.05, -0.05]  # [rad] q(0) - q_ref(0): "maximum error during the initial time"
  plant:
    coriolis: consistent        # Christoffel-consistent C (the printed c21 = 0.3418 is not)
    link_lengths: [0.445, 0.355]
    payload:
      mass: 0.5                 # [kg] unknown tip payload ...
      change: {time: 25.0, mass: 1.0}   # ... that doubles half-way: the "payload variation"
    friction:
      viscous_scale: 1.2        # real friction 20 % above the nominal model's
      coulomb_scale: 1.5
      coulomb_width: 0.01       # [rad/s] tanh smoothing of the plant's Coulomb term
  controller:
    law_form: paper             # eq. (13) as printed, closed loop eq. (14)
    model_coriolis: printed     # the controller knows eq. (4) exactly as printed
    loop: solve
    gains: {alpha: 2.0, b1: 50.0, b2: 5.0, xi: 0.5, b3: 50.0, b4: 0.5}
    grnn: {points: [3, 3, 2, 2], chi_points: [3, 3], spread: 1.0, margin: 0.2, input_coupling: full}
    mlp: {hidden: 20, hidden_gain: 0.5, init_scale: 1.0, seed: 0, feature_scaling: sqrt_width}
  saturation: {kind: sin_atan}
  timing: {T: 50.0, Ts: 0.001, substeps: 1, seed: 0}
  metrics: {units: deg, chatter_window: 0.02, chatter_skip: 1.0}
trials:
  - name: sat
    controller: {kind: grnn}
    saturation: {kind: sat}
  - name: tanh
    controller: {kind: grnn}
    saturation: {kind: tanh}
  - name: sin_atan
    controller: {kind: grnn}
    saturation: {kind: sin_atan}
