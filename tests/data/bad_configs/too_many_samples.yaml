# expect: trials[0].timing
experiment: bad
trials:
  - name: a
    timing:
      T: 100000
      Ts: 0.001
