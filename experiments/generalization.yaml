# Generalisation on SEALED TEST SEEDS (experiments/README.md "Sealed split"): the randomised scenes of
# probdet simulate random on seeds 10000 and up, which no other file may name. Run only to REPORT, at the
# end; never to choose a parameter, model, threshold or rule (use generalization_design.yaml for that).
#   probdet compare experiments/generalization.yaml
#
# The test split is seeds 10000-10199. Measured: these 40 seeds (10000-10039) took 21 min 27 s with
# --jobs 2 on two cores shared with other work (526 CPU-s, about 13 CPU-s a seed for the simulation and
# four methods); all 200 would take about 2600 CPU-s (some 22 min of two idle cores, hours when shared),
# so this file runs the first 40. The full split, to paste over `seeds:` when there is the time:
# seeds: [10000, 10001, 10002, 10003, 10004, 10005, 10006, 10007, 10008, 10009, 10010, 10011, 10012, 10013, 10014, 10015, 10016, 10017, 10018, 10019, 10020, 10021, 10022, 10023, 10024, 10025, 10026, 10027, 10028, 10029, 10030, 10031, 10032, 10033, 10034, 10035, 10036, 10037, 10038, 10039, 10040, 10041, 10042, 10043, 10044, 10045, 10046, 10047, 10048, 10049, 10050, 10051, 10052, 10053, 10054, 10055, 10056, 10057, 10058, 10059, 10060, 10061, 10062, 10063, 10064, 10065, 10066, 10067, 10068, 10069, 10070, 10071, 10072, 10073, 10074, 10075, 10076, 10077, 10078, 10079, 10080, 10081, 10082, 10083, 10084, 10085, 10086, 10087, 10088, 10089, 10090, 10091, 10092, 10093, 10094, 10095, 10096, 10097, 10098, 10099, 10100, 10101, 10102, 10103, 10104, 10105, 10106, 10107, 10108, 10109, 10110, 10111, 10112, 10113, 10114, 10115, 10116, 10117, 10118, 10119, 10120, 10121, 10122, 10123, 10124, 10125, 10126, 10127, 10128, 10129, 10130, 10131, 10132, 10133, 10134, 10135, 10136, 10137, 10138, 10139, 10140, 10141, 10142, 10143, 10144, 10145, 10146, 10147, 10148, 10149, 10150, 10151, 10152, 10153, 10154, 10155, 10156, 10157, 10158, 10159, 10160, 10161, 10162, 10163, 10164, 10165, 10166, 10167, 10168, 10169, 10170, 10171, 10172, 10173, 10174, 10175, 10176, 10177, 10178, 10179, 10180, 10181, 10182, 10183, 10184, 10185, 10186, 10187, 10188, 10189, 10190, 10191, 10192, 10193, 10194, 10195, 10196, 10197, 10198, 10199]
format: probdet-experiment/1
description: >
  Generalisation: the four detection methods with their default parameters on randomised scenes
  (probdet simulate random, docs/simulator.md) of sealed test seeds 10000-10039, never used in
  development; pooled R, P, F and F against each factor of the scenes (focal length, floor-to-object
  colour distance, turn rate, odometry error, occlusions, mover speed, mover range, glossy floor, cast
  shadows, exposure), and the probabilistic detector with all its physics options on.
scenarios: [random]
methods:
  - previous
  - simple
  - paper
  - probabilistic
  # the probabilistic detector with all its physics options on (chosen on design seeds 0-79 only,
  # experiments/detector_physics_design.yaml; off by default because they cost the headline scenes)
  - {method: probabilistic, label: probabilistic_all_options, params: {ego_scale: true, trans_scale_sigma: 0.05, yaw_bias_sigma: 0.05, depth_mixture: 1.0, lit_floor: true, centre_motion: turn, edge_prior: 0.05, floor: {robust_h: 0.75}, scan_grace_s: 0.2}}
seeds: [10000, 10001, 10002, 10003, 10004, 10005, 10006, 10007, 10008, 10009, 10010, 10011, 10012, 10013, 10014, 10015, 10016, 10017, 10018, 10019, 10020, 10021, 10022, 10023, 10024, 10025, 10026, 10027, 10028, 10029, 10030, 10031, 10032, 10033, 10034, 10035, 10036, 10037, 10038, 10039]
metrics: [R, P, F]
interval: t
report:
  overlay: {scenario: random, seed: 10000, frames: 6}
