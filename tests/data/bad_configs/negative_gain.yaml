# expect: trials[0].controller.gains.b1
experiment: bad
trials:
  - name: a
    controller:
      gains:
        b1: -3
