# expect: trials[1].plant.payload.mas
experiment: bad
defaults:
  plant: {payload: {mass: 1.0}}
trials:
  - name: a
  - name: b
    plant:
      payload: {mas: 2.0}
