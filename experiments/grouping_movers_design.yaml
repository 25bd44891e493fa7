# The grouping options for a person's footprint and the gate against tracks beside a nearer moving
# contact (docs/probabilistic.md "Grouping at movers"), against the defaults, on DESIGN seeds 0-79
# of the randomised scenes (experiments/README.md "Sealed split"). All are off by default.
#   probdet compare experiments/grouping_movers_design.yaml --jobs 2
format: probdet-experiment/1
description: >
  The probabilistic detector's grouping at movers on randomised scenes, design seeds 0-79: no link
  longer than a footprint (link_max_m), groups wider than a stride cut (extent_max_m), the bearing
  from the contact (contact_m), farther groups beside a nearer one dropped (flank_reach_m), and no
  track where the contact lies beside a nearer moving one (mover_occlusion); pooled R, P, F.
scenarios: [random]
methods:
  - probabilistic
  - {method: probabilistic, label: link, params: {link_max_m: 0.6}}
  - {method: probabilistic, label: extent, params: {extent_max_m: 1.0}}
  - {method: probabilistic, label: contact, params: {contact_m: 0.3}}
  - {method: probabilistic, label: link_flank, params: {link_max_m: 0.6, flank_reach_m: 0.4}}
  - {method: probabilistic, label: mover_occlusion, params: {mover_occlusion: true}}
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79]
metrics: [R, P, F]
interval: t
