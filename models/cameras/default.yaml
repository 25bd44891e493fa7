# Default camera: 320x240 image, hyperbolic mirror (b, c of a common small mirror), mirror focus
# about 1.04 m above the floor; the usable annulus 20-115 px sees the floor from 0.30 to 4.5 m.
format: probdet-camera/1
model: hyperbolic
b: 0.0234
c: 0.0365
f: 320.0
Z: -1.0
cx: 160.0
cy: 120.0
r_min_px: 20
r_max_px: 115
mount: {x: 0.0, y: 0.0}
pixel_sigma: 0.7
width: 320
height: 240
