# Another hyperbolic mirror (b = 30 mm, c = 40 mm: b/c = 0.75 against the default's 0.64) with a
# longer lens (f = 500 px), mounted higher (focus 1.24 m above the floor); the annulus 20-110 px
# sees the floor from 0.35 to 4.5 m.
format: probdet-camera/1
model: hyperbolic
b: 0.030
c: 0.040
f: 500.0
Z: -1.2
cx: 158.0
cy: 121.0
r_min_px: 20
r_max_px: 110
mount: {x: 0.0, y: 0.0}
pixel_sigma: 0.7
width: 320
height: 240
