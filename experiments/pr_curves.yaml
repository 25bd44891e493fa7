# Precision-recall curves: the probabilistic method's gate confidence and the paper's CE tolerance
# swept on the same scenarios; simple and previous as single operating points.
format: probdet-experiment/1
description: >
  Operating points: probabilistic.confidence (the chi-square gate and the posterior needed to call
  a point moving) and paper.epsilon_m (the classification equation's floor tolerance), each swept
  while the other methods run once, pooled over the Table 2 and Table 3 scenarios.
scenarios: [table2_pass_robot, p1, p2, p3, p4, p5]
methods: [previous, simple, paper, probabilistic]
seeds: [0, 1, 2]
sweep:
  grid:
    probabilistic.confidence: [0.5, 0.8, 0.9, 0.95, 0.99, 0.999]
    paper.epsilon_m: [0.03, 0.05, 0.1, 0.2, 0.4]
