# A small valid experiment used by the config and CLI tests (T = 1 s).
experiment: good
description: two short trials with a 1 kg payload mismatch
defaults:
  timing: {T: 1.0, Ts: 0.001}
  plant: {payload: {mass: 1.0}}
trials:
  - name: smc
    controller: {kind: smc}
  - name: grnn
    controller: {kind: grnn}
