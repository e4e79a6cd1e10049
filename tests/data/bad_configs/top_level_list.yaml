# expect: top level
- experiment: bad
- trials: []
