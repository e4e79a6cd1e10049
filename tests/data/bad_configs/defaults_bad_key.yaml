# expect: defaults.plant.frictionn
experiment: bad
defaults:
  plant:
    frictionn: {viscous_scale: 2}
trials:
  - name: a
  - name: b
