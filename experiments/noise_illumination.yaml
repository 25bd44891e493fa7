# Illumination change: the light changes by a factor 40 percent into every sequence (over 0.5 s).
format: probdet-experiment/1
description: >
  Illumination change sweep: every channel's gain goes to 0.4 .. 1.6 (1: no change) over half a
  second, 40 % into the sequence, while a person walks on route A or B. The floor colours learnt
  at the start no longer fit after the change.
scenarios: [p1, p2]
methods: [previous, paper, probabilistic]
seeds: [0, 1, 2]
sweep:
  parameter: sim.illumination.factor
  values: [0.4, 0.6, 0.8, 1.0, 1.25, 1.6]
