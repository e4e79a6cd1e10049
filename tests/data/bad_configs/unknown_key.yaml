# expect: trials[0].controller.gainz
experiment: bad
trials:
  - name: a
    controller:
      gainz: {b1: 1}
