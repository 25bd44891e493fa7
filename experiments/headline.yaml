# The README's main job: the paper's deterministic methods against the probabilistic method on the
# built-in simulated suite (the paper's Table 2 pass-by and Table 3 patterns). Sized to finish,
# simulation included, in a few minutes on two cores:
#   probdet compare experiments/headline.yaml
format: probdet-experiment/1
description: >
  Baseline against probabilistic detection. The paper's method (classification equation with the
  dynamic threshold), its simple variant (constant threshold) and the previous method (panorama and
  background motion, ref. [26]) against our probabilistic detector (mirror-Jacobian noise, Kalman
  gate, evidence over time), on the Table 2 pass-by and the five Table 3 patterns.
scenarios: [table2_pass_robot, p1, p2, p3, p4, p5]
methods: [previous, simple, paper, probabilistic]
seeds: [0, 1, 2, 3]
metrics: [R, P, F]
interval: t
report:
  overlay: {scenario: p2, seed: 0, frames: 6}
