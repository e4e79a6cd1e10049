# expect: trials[0].controller.grnn.points
experiment: bad
trials:
  - name: a
    controller:
      kind: grnn
      grnn:
        points: [3, 0, 2, 2]
