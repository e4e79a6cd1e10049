# A logged run read from a ROS 2 bag (source: log, bag:) beside its simulation twin (source:
# sim). The bag sample.mcap (beside this file) is NOT from a real arm: it is the `twin` trial
# of hardware-vs-sim.yaml, simulated and exported at 100 Hz with
# `scararepro export --format mcap --every 10` (the same run as sample.csv; docs/logs.md).
# Reading bags needs the ros extra: pip install 'scararepro[ros]'.
# Replace `path`, `bag` and `metadata` with your own recording (docs/logs.md, "ROS bags").
experiment: hardware-vs-sim-bag
description: >-
  Logged trial read from an MCAP bag (here a SIMULATED stand-in, exported at 100 Hz) beside
  its 1 kHz simulation twin: GRNN-SMC with sin(atan) saturation, joint-space Lissajous,
  1 kg payload, T = 5 s.
defaults:
  controller: {kind: grnn}
  saturation: {kind: sin_atan}
  metrics: {units: deg}
  plant: {link_lengths: [0.445, 0.355]}
trials:
  - name: twin
    source: sim
    timing: {T: 5, Ts: 0.001}
    plant: {payload: {mass: 1.0}}
  - name: logged
    source: log
    path: sample.mcap
    units: {angle: rad}
    resample: refuse
    bag:
      joints: [joint1, joint2]           # JointState.name entries of joints 1 and 2
      q: {topic: /joint_states, field: position}
      dq: {topic: /joint_states, field: velocity}
      u: {topic: /joint_commands, field: effort}
      q_ref: {topic: /reference, field: position}
      dq_ref: {topic: /reference, field: velocity}
      delta_hat: {topic: /delta_hat, field: effort}
      time: header                       # header stamps (or: receive)
      command_hold: zoh                  # u between its messages under resample: linear
    metadata:
      robot: "none: simulated SR-800 (scararepro twin), not hardware"
      date: "2026-12-15"
      controller: "GRNN-SMC, sin(atan) saturation, default gains"
      notes: "the twin trial, exported with scararepro export --format mcap --every 10"
