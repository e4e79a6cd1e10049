# A logged run (source: log) beside its simulation twin (source: sim), same trajectory and
# gains. The log sample.csv (beside this file) is NOT from a real arm: it is this file's `twin`
# trial, simulated and exported at 100 Hz (`scararepro export RUN/hardware-vs-sim/twin
# --every 10`; docs/logs.md, "The sample log"; `scararepro init DIR` writes configs/ and
# docs/ into DIR).
# Replace `path` and `metadata` with your own recording to compare hardware with simulation.
experiment: hardware-vs-sim
description: >-
  Logged trial (here a SIMULATED stand-in, exported at 100 Hz) beside its 1 kHz simulation
  twin: GRNN-SMC with sin(atan) saturation, joint-space Lissajous, 1 kg payload, T = 5 s.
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
    path: sample.csv
    units: {angle: rad, time: s}
    resample: refuse
    metadata:
      robot: "none: simulated SR-800 (scararepro twin), not hardware"
      date: "2026-12-13"
      controller: "GRNN-SMC, sin(atan) saturation, default gains"
      notes: "the twin trial, exported with scararepro export --every 10"
