# The default mirror behind a 640x480 camera with twice the focal length: the same floor ring
# (0.30 to 4.5 m) at twice the resolution, the mirror axis a few pixels off the image centre.
format: probdet-camera/1
model: hyperbolic
b: 0.0234
c: 0.0365
f: 640.0
Z: -1.0
cx: 322.0
cy: 236.0
r_min_px: 40
r_max_px: 230
mount: {x: 0.0, y: 0.0}
pixel_sigma: 0.7
width: 640
height: 480
