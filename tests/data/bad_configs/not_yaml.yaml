# expect: line
experiment: bad
trials: [ {name: a, controller: {kind: smc}
  - what: : [
