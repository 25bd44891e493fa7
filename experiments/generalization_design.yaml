# Development form of experiments/generalization.yaml: the same randomised scenes on a few DESIGN
# seeds (0-199, experiments/README.md "Sealed split"). Use this one, never the test seeds, to look
# at failures and to choose anything.
#   probdet compare experiments/generalization_design.yaml
format: probdet-experiment/1
description: >
  The four detection methods on randomised scenes (probdet simulate random: camera, room, clutter,
  people, ego-motion, odometry errors and light drawn per seed, docs/simulator.md), design seeds 0-7;
  pooled R, P, F and F against each factor of the scenes.
scenarios: [random]
methods:
  - previous
  - simple
  - paper
  - probabilistic
  - {method: probabilistic, label: probabilistic_all_options, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75}, scan_grace_s: 0.2}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7]
metrics: [R, P, F]
interval: t
report:
  overlay: {scenario: random, seed: 0, frames: 6}
