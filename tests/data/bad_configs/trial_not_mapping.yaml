# expect: trials[0]
experiment: bad
trials:
  - just a string
