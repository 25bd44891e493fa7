# Paper Table 2 under the paper's own conditions (issue 20): the pass-by of two robots in a lab-sized
# room whose skirting boards and furniture bases lie close to a plain floor's colour.
format: probdet-experiment/1
description: >
  Paper Table 2 under its conditions: another robot passes 0.8-1.2 m away while the robot drives
  straight, in a lab-sized room with a one-colour floor ("the color of the floor is not complex"),
  skirting boards and furniture bases 14-24 grey levels from the floor colour, the usual contact
  shadows and a light drifting 3-6 % over the run. Published: Previous R 0.18 P 0.25 F 0.21, Simple
  0.63 / 0.13 / 0.21, the paper's method 0.94 / 0.77 / 0.85. Every method with the parameters fixed
  in docs/paper-method.md before this scenario's results existed; paper runs the paper's processing
  loop (chained, docs/paper-method.md step 8, fixed before it ran here), paper_every_frame the one
  threshold array of the first results.
scenarios: [table2_paper_conditions]
methods:
  - previous
  - simple
  - {method: paper, params: {lower_moving: true, chained: true}}
  - {method: paper, label: paper_every_frame, params: {lower_moving: true}}
  - probabilistic
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
