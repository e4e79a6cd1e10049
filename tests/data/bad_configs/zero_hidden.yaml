# expect: trials[0].controller.mlp.hidden
experiment: bad
trials:
  - name: a
    controller:
      kind: mlp
      mlp: {hidden: 0}
