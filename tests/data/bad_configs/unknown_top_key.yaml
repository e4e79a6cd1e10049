# expect: trial
experiment: bad
trial:
  - name: a
