# expect: trials[0].timing.Ts
experiment: bad
trials:
  - name: a
    timing:
      T: 1
      Ts: 0
