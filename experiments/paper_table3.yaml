# Paper Table 3 (Section 4.4): a person and the robot on five movement patterns.
format: probdet-experiment/1
description: >
  Paper Table 3: pattern 1 walking on route A, 2 walking on route B, 3 running on route A,
  4 running on route B, 5 the robot rotating while a person walks past. The paper's method against
  the probabilistic method, ten seeds each.
scenarios: [p1, p2, p3, p4, p5]
methods: [paper, probabilistic]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
