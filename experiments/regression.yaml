# The regression suite: detection scores on simulator seeds, pinned by a recorded baseline with
# tolerances (regression_baseline.json) instead of by bounds in unit tests. When the simulator or a
# detector changes, the check says what moved; a deliberate change re-records the baseline.
#   python experiments/check_regression.py --jobs 2          # run (or resume) every group, then check
#   python experiments/check_regression.py --short           # the short form the test suite runs
#   python experiments/check_regression.py --update          # re-record the baseline (say why in the commit)
# Each group is an experiment (the keys of probdet-experiment/1 without 'format'); group G writes
# results/regression/G/. The groups hold the cells that tests/detectors/test_regression.py and
# test_other_cameras.py used to bound.
format: probdet-regression/1
description: >
  Detection scores (N_A, N_O, N_C; R, P, F of eq. 15) of every method on the simulated cells that
  the unit tests used to bound, checked against a stored baseline.
baseline: regression_baseline.json
groups:
  # paper Table 2's pass-by of two robots, all four methods, full 8 s (the tests asserted paper > simple,
  # paper > previous + 0.2, probabilistic P >= 0.8 and F > paper + 0.1, pooled over these seeds)
  - name: table2
    scenarios: [table2_pass_robot]
    methods: [previous, simple, paper, probabilistic]
    seeds: [0, 1, 2, 3]
  # the robot drives past static objects only: every detection is a false alarm (the tests bounded
  # them after the first second; seed 1 sees far walls, where windows not re-centred on the filtered
  # point slide along the wall-floor edge)
  - name: static_drive
    scenarios: [static_drive]
    methods:
      - paper
      - probabilistic
      - {method: probabilistic, label: prob_no_recentre, params: {recentre: false}}
    seeds: [0, 1]
  # the light drops or rises mid-sequence: without the global gain between frames, Lucas-Kanade
  # shifts windows on every edge (the test asserted P >= 0.9 with the gain, 0.1 better than without)
  - name: illumination
    scenarios: [illumination_change]
    methods:
      - probabilistic
      - {method: probabilistic, label: prob_no_gain, params: {gain_compensation: false}}
    seeds: [0]
  # a person crossing the robot's path, 2 s, through the other shipped cameras (the test asserted
  # R >= 0.7 and P >= 0.9 on each)
  - name: cameras
    scenarios: [p2]
    methods: [probabilistic]
    seeds: [0]
    duration_s: 2.0
    sweep: {parameter: sim.camera, values: [vga, wide, low, steep]}
  # the short form (tests/experiments/test_regression_baseline.py): the same crossing, 2 s, through
  # the default camera and the off-centre mount, the paper's method and the probabilistic one
  - name: short
    short: true
    scenarios: [p2]
    methods: [paper, probabilistic]
    seeds: [0]
    duration_s: 2.0
    sweep: {parameter: sim.camera, values: [default, offset]}
