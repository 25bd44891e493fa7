# Camera noise: the simulated sensor's pixel noise from none to six times the scenarios' default.
format: probdet-experiment/1
description: >
  Pixel noise sweep: 1-sigma camera noise of 0 to 12 grey levels (the scenarios use 2) on the
  walking patterns, for the paper's method, the previous method and the probabilistic method.
scenarios: [p1, p2]
methods: [previous, paper, probabilistic]
seeds: [0, 1, 2]
sweep:
  parameter: sim.pixel_noise_sigma
  values: [0, 2, 4, 8, 12]
