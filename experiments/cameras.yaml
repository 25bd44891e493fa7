# Other cameras: the same scenes (people, routes, rooms, noise) seen through each camera model
# shipped in models/cameras/, each with the scenarios' own per-seed jitter of the mirror centre
# (up to 3 px) and the focal length (within 10 %).
#   probdet compare experiments/cameras.yaml
format: probdet-experiment/1
description: >
  The paper's method and the probabilistic detector on other cameras: the default one, the same
  mirror at twice the resolution (vga), behind a shorter lens (wide), on a smaller robot (low:
  the floor seen to 3.2 m only), another mirror and lens (steep), and a mirror mounted off the
  robot's centre (offset). No parameter changes between cameras: every pixel-dependent quantity
  comes from the camera model.
scenarios: [table2_pass_robot, p1, p2, p5]
methods: [paper, probabilistic]
seeds: [0, 1, 2]
metrics: [R, P, F]
interval: t
sweep:
  parameter: sim.camera
  values: [default, vga, wide, low, steep, offset]
