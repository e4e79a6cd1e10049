# expect: trials[0].controller.kind
experiment: bad
trials:
  - name: a
    controller: {kind: pid}
