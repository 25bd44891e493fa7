# The floor test under other light (docs/probabilistic.md, "The floor under other light"): the
# probabilistic detector with eq. 9 alone (its default) against lit_floor (shadows and specular
# highlights read as floor), on the randomised design seeds 0-39 (the ones the option's parameters
# were chosen on); seeds 40-79 confirm it (edit `seeds`). Pooled R, P, F and F per factor bin, among
# them glossy_floor and cast_shadows.
#   probdet compare experiments/floor_light.yaml
format: probdet-experiment/1
description: >
  Probabilistic detector: eq. 9's floor test alone against the floor under other light
  (lit_floor: a shadow's brightness band and a white highlight fitted before the chromaticity
  distortion is measured), design seeds 0-39 of the randomised scenes.
scenarios: [random]
methods:
  - probabilistic
  - {method: probabilistic, label: lit_floor, params: {lit_floor: true}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39]
metrics: [R, P, F]
interval: t
