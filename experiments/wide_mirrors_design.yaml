# Wide mirrors (rims beyond the horizon, docs/camera.md "floor_r_max_px"): randomised scenes whose camera always
# has one, on DESIGN seeds (experiments/README.md "Sealed split"). The default draw gives about 5-6 % of the
# seeds a wide rim; this one gives it to every seed whose image leaves room (short focal lengths, 320x240).
#   probdet compare experiments/wide_mirrors_design.yaml
format: probdet-experiment/1
description: >
  The paper's method and the probabilistic detector (defaults and all physics options) on randomised scenes
  seen through wide mirrors, whose rim images walls and ceiling beyond the horizon; design seeds 0-9.
scenarios:
  - {scenario: random, label: random_wide, sim: {random: {camera: {focal_px: [200, 230], p_vga: 0.0, p_wide: 1.0}}}}
methods:
  - paper
  - probabilistic
  - {method: probabilistic, label: probabilistic_all_options, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75}, scan_grace_s: 0.2}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
metrics: [R, P, F]
interval: t
