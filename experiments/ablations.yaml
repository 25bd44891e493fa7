# What each part of the probabilistic method is worth: switch one off at a time.
format: probdet-experiment/1
description: >
  Ablations of the probabilistic detector: isotropic range-independent floor noise instead of the
  mirror Jacobian (jacobian_noise false), odometry errors ignored (odometry_noise false), and no
  evidence over time (temporal false: every track restarts each frame); the paper's method for
  reference.
scenarios: [table2_pass_robot, p1, p2, p3, p4, p5]
methods:
  - paper
  - probabilistic
  - {method: probabilistic, label: no_jacobian, params: {jacobian_noise: false}}
  - {method: probabilistic, label: no_odometry_noise, params: {odometry_noise: false}}
  - {method: probabilistic, label: no_temporal, params: {temporal: false}}
seeds: [0, 1, 2, 3, 4]
