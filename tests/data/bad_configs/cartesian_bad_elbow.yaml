# expect: trials[0].trajectory.elbow
experiment: bad
trials:
  - name: a
    trajectory: {space: cartesian, elbow: sideways}
