# expect: timing
experiment: bad
defaults:
  timing: {T: 1}
  timing: {T: 2}
trials:
  - name: a
