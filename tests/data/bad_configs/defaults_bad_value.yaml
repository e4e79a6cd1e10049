# expect: defaults.timing.Ts
experiment: bad
defaults:
  timing: {Ts: -0.001}
trials:
  - name: a
