# Partner detection (Section 4.2): E1 and E2 (eqs. 13, 14) of the paper's friendliness space map and
# our evidence grid on the simulated interaction scenarios.
format: probdet-experiment/1
description: >
  Person-level E1 (the robot chooses the person the labelers agree on: the person nearest its
  reported position, within 0.5 m) and E2 (the robot's choice is somebody) of the paper's friendliness
  space map (eqs. 1-5; published E1 0.95, E2 0.87) and our decaying evidence grid, twenty simulated
  sessions per scenario; the cell-level E1_cell, E2_cell beside them.
task: partner
scenarios: [interaction_default, interaction_teasing, interaction_two_callers, interaction_passers_by]
methods: [paper, evidence]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
metrics: [E1, E2, E1_cell, E2_cell]
