# Odometry noise: scale the wheels' random errors of every simulated sequence (0: perfect odometry,
# 1: the scenario's own model, 8: eight times its sigmas), plus the scenario whose wheels report
# 3 percent too far (a bias that no sigma describes).
format: probdet-experiment/1
description: >
  Odometry noise sweep: the random terms of the simulated wheel odometry scaled by 0 to 8 on the
  walking patterns and the rotation, and odometry_scale_3pct (wheels 3 % long) as a biased case.
scenarios: [p1, p2, p5, odometry_scale_3pct]
methods: [paper, probabilistic]
seeds: [0, 1, 2]
sweep:
  parameter: sim.odometry_noise_scale
  values: [0, 1, 2, 4, 8]
