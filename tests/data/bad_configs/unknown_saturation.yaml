# expect: trials[0].saturation.kind
experiment: bad
trials:
  - name: a
    saturation: {kind: sigmoid}
