# The default mirror and lens mounted off the robot's centre: the mirror axis 0.12 m forward and
# 0.06 m to the right of the robot origin, the mirror axis at pixel (165, 116) rather than the
# image centre, and a smaller usable annulus (20-110 px: the floor from 0.30 to 3.8 m).
format: probdet-camera/1
model: hyperbolic
b: 0.0234
c: 0.0365
f: 320.0
Z: -1.0
cx: 165.0
cy: 116.0
r_min_px: 20
r_max_px: 110
mount: {x: 0.12, y: -0.06}
pixel_sigma: 0.7
width: 320
height: 240
