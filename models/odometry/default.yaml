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
# What the odometry of a ground robot can physically report; odometry read from a sequence,
# a bag or a video beyond these is refused (theta in degrees, x and y in millimetres, a jump).
# Speed over the floor [m/s], turn rate [rad/s], change of velocity [m/s^2] (about 1 g).
limits: {speed_m_s: 3.0, yaw_rate_rad_s: 6.0, accel_m_s2: 10.0}
