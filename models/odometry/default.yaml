# Wheel odometry of a small differential-drive robot: no bias, 2 % translation noise,
# 2 % rotation noise per radian turned, 0.01 rad per metre driven.
format: probdet-odometry/1
scale_error: 0.0
heading_drift_rad_per_m: 0.0
trans_frac: 0.02
trans_floor_m: 0.0005
rot_frac: 0.02
rot_per_m: 0.01
rot_floor_rad: 0.0005
