# Both thigh-IMU hip angles, one sample (400 Hz on the exoskeleton).
# Sagittal hip angle, flexion positive, in radians.

int64 stamp_ns      # sample time, integer nanoseconds (the hardware clock, never the wall clock)
uint32 seq          # IMU sample sequence number (consecutive; a jump is a dropped sample)
float64 left_rad    # left hip angle
float64 right_rad   # right hip angle
