# The probabilistic detector's physics options (issue 19 item 4) on DESIGN seeds 0-79 of the
# randomised scenes (experiments/README.md "Sealed split"): each option alone and together, against
# the defaults. All are off by default because each costs the headline scenes up to 0.01-0.02 F
# (the edge hypothesis costs its head-on passes far more; docs/probabilistic.md); this is where to
# measure a change to them.
#   probdet compare experiments/detector_physics_design.yaml --jobs 2
format: probdet-experiment/1
description: >
  The probabilistic detector with its defaults and with its physics options on randomised scenes,
  design seeds 0-79: the odometry's rotation factor estimated online (ego_scale), also its translation
  factor and yaw per metre (trans_scale_sigma, yaw_bias_sigma), the measurement noise of a tracking
  window that straddles a nearer surface (depth_mixture), the occlusion-junction gate
  (occlusion_gate), the floor test under shade and highlights (lit_floor), Lucas-Kanade's turn bias taken out
  (centre_motion), the hypothesis of a static edge above the floor (edge_prior), the floor test under
  shade and highlights with robust floor statistics (lit_floor, floor.robust_h), and all together; pooled R, P, F and F against each factor of the scenes.
scenarios: [random]
methods:
  - probabilistic
  - {method: probabilistic, label: ego_rotation, params: {ego_scale: true}}
  - {method: probabilistic, label: depth_mixture, params: {depth_mixture: 1.0}}
  - {method: probabilistic, label: occlusion_gate, params: {occlusion_gate: true}}
  - {method: probabilistic, label: lit_floor, params: {lit_floor: true}}
  - {method: probabilistic, label: ego_all_mixture, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0}}
  - {method: probabilistic, label: centre_motion, params: {centre_motion: turn}}
  - {method: probabilistic, label: edge, params: {edge_prior: 0.05}}
  - {method: probabilistic, label: lit_robust_floor, params: {lit_floor: true, floor: {robust_h: 0.75}}}
  - {method: probabilistic, label: all_options, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75}}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79]
metrics: [R, P, F]
interval: t
