# The same wheels with a 3 % distance scale error (worn or mis-measured wheel radius).
format: probdet-odometry/1
scale_error: 0.03
heading_drift_rad_per_m: 0.0
trans_frac: 0.02
trans_floor_m: 0.0005
rot_frac: 0.02
rot_per_m: 0.01
rot_floor_rad: 0.0005
