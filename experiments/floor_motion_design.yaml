# The floor-motion test (probdet/floor/parallax.py, floor.motion_test) on DESIGN seeds 0-79 of the
# randomised scenes (experiments/README.md "Sealed split"): the test against the defaults, a looser
# motion_light_max than its default (1.25, chosen on these seeds; docs has the sweep), the test on every k-th ray
# (motion_ray_step, for speed), the test with the turn term (centre_motion: turn; docs "As defaults?"), that pair
# on every 2nd, 3rd, 4th and 6th sample of each ray (motion_sample_step, for speed), and the test beside the other
# physics options.
# docs/probabilistic.md "The floor's own motion" has the figures.
#   probdet compare experiments/floor_motion_design.yaml --jobs 2
format: probdet-experiment/1
description: >
  The probabilistic detector with and without the floor-motion test (a ray sample that does not show,
  under odometry, the floor it showed a frame ago is not floor) on randomised scenes, design seeds 0-79;
  a looser bound on how much a change of light may brighten the floor between frames (motion_light_max 2); the test on
  every 2nd, 3rd, 4th and 6th ray and the neighbours of a failing one (motion_ray_step); the test with the turn
  term, also on every 2nd, 3rd, 4th and 6th sample of a ray and the samples beside a failing one
  (motion_sample_step); and
  the test with all the physics options. Pooled R, P, F and F against each factor of the scenes.
scenarios: [random]
methods:
  - probabilistic
  - {method: probabilistic, label: motion, params: {floor: {motion_test: 0.999}}}
  - {method: probabilistic, label: motion_light_2, params: {floor: {motion_test: 0.999, motion_light_max: 2.0}}}
  - {method: probabilistic, label: motion_step_2, params: {floor: {motion_test: 0.999, motion_ray_step: 2}}}
  - {method: probabilistic, label: motion_step_3, params: {floor: {motion_test: 0.999, motion_ray_step: 3}}}
  - {method: probabilistic, label: motion_step_4, params: {floor: {motion_test: 0.999, motion_ray_step: 4}}}
  - {method: probabilistic, label: motion_step_6, params: {floor: {motion_test: 0.999, motion_ray_step: 6}}}
  - {method: probabilistic, label: turn_motion, params: {centre_motion: turn, floor: {motion_test: 0.999}}}
  - {method: probabilistic, label: turn_motion_s2, params: {centre_motion: turn, floor: {motion_test: 0.999, motion_sample_step: 2}}}
  - {method: probabilistic, label: turn_motion_s3, params: {centre_motion: turn, floor: {motion_test: 0.999, motion_sample_step: 3}}}
  - {method: probabilistic, label: turn_motion_s4, params: {centre_motion: turn, floor: {motion_test: 0.999, motion_sample_step: 4}}}
  - {method: probabilistic, label: turn_motion_s6, params: {centre_motion: turn, floor: {motion_test: 0.999, motion_sample_step: 6}}}
  - {method: probabilistic, label: all_options, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75}}}
  - {method: probabilistic, label: all_options_motion, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75, motion_test: 0.999}}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79]
metrics: [R, P, F]
interval: t
