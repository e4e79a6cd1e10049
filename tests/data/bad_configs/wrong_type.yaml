# expect: trials[0].timing.T
experiment: bad
trials:
  - name: a
    timing:
      T: fast
