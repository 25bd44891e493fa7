# Paper Table 2 (Section 4.3): the robot and another robot pass each other; previous, simple and
# the paper's method, and our probabilistic method beside them.
format: probdet-experiment/1
description: >
  Paper Table 2: the robot and another robot pass each other, 0.8-1.2 m apart. The paper published
  Previous R 0.18 P 0.25 F 0.21, Simple 0.63 / 0.13 / 0.21 and its own method 0.94 / 0.77 / 0.85 on
  one real sequence; here every method runs on the same ten simulated sequences.
scenarios: [table2_pass_robot]
methods: [previous, simple, paper, probabilistic]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
report:
  overlay: {scenario: table2_pass_robot, frames: 6}
