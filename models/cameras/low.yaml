# A smaller robot: the default mirror and lens with the mirror focus 0.74 m above the floor
# (Z = -0.7). The same annulus then sees the floor from 0.21 to only 3.2 m.
format: probdet-camera/1
model: hyperbolic
b: 0.0234
c: 0.0365
f: 320.0
Z: -0.7
cx: 160.0
cy: 120.0
r_min_px: 20
r_max_px: 115
mount: {x: 0.0, y: 0.0}
pixel_sigma: 0.7
width: 320
height: 240
