# The mechanism of Section 3.2.2 (issue 20, item 2): the constant threshold (simple) and the dynamic
# one (paper) against the obstacle-to-floor colour distance, sigma_start and dsigma.
format: probdet-experiment/1
description: >
  Where the dynamic threshold helps: simple and paper on table2_paper_conditions with the colour
  distance of skirting boards and furniture bases to the floor set to 8, 20 and 40 grey levels (the
  scenario draws 14-24), and the starting threshold sigma_start (both methods) and the paper's
  decrement dsigma swept around their defaults (8 and 0.5); paper_prev_rule is the paper method with
  the threshold rule before issue 20 (only relocated rays keep sigma - dsigma). The fraction of
  boundary points placed beyond the true boundary comes from experiments/paper_boundary.py.
scenarios: [table2_paper_conditions]
methods:
  - simple
  - {method: paper, params: {lower_moving: true}}
  - {method: paper, label: paper_prev_rule, params: {lower_moving: false}}
seeds: [0, 1, 2]
sweep:
  grid:
    sim.contrast: [8, 20, 40]
    simple.sigma_start: [6, 8, 10]
    paper.sigma_start: [6, 8, 10]
    paper.dsigma: [0.25, 0.5, 1.0]
