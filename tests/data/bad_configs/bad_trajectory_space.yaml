# expect: trials[0].trajectory.space
experiment: bad
trials:
  - name: a
    trajectory: {space: polar}
