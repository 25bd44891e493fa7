# The default mirror behind a shorter lens (f = 250 px): the floor ring 0.35 to 4.55 m fills only
# 18-90 px of the 320x240 image, so a pixel covers more floor; the axis 3 px right and 6 px down.
format: probdet-camera/1
model: hyperbolic
b: 0.0234
c: 0.0365
f: 250.0
Z: -1.0
cx: 163.0
cy: 126.0
r_min_px: 18
r_max_px: 90
mount: {x: 0.0, y: 0.0}
pixel_sigma: 0.7
width: 320
height: 240
