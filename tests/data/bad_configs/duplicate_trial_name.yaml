# expect: trials[1].name
experiment: bad
trials:
  - name: a
  - name: a
