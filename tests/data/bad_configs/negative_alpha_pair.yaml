# expect: trials[0].controller.gains.alpha
experiment: bad
trials:
  - name: a
    controller:
      gains:
        alpha: [1.0, -2.0]
