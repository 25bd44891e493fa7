# How much odometry noise the probabilistic detector should assume: its odometry model's
# translation and rotation noise per metre, against data with the scenarios' own odometry errors.
format: probdet-experiment/1
description: >
  The probabilistic detector's assumed odometry noise (probabilistic.odometry.trans_frac, the
  translation error per metre driven) from ten times too small to four times too large, on the
  crossing pattern and on odometry that is 3 % long.
scenarios: [p2, p4, odometry_scale_3pct]
methods: [paper, probabilistic]
seeds: [0, 1, 2]
sweep:
  parameter: probabilistic.odometry.trans_frac
  values: [0.002, 0.005, 0.01, 0.02, 0.04, 0.08]
