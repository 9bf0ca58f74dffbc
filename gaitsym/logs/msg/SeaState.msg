# Series elastic actuator encoders, one sample (400 Hz on the exoskeleton).
# Deflection of the elastic element = theta_rad - q_rad.

int64 stamp_ns      # sample time, integer nanoseconds
uint32 seq          # encoder sample sequence number
float64 theta_rad   # motor-side angle theta
float64 q_rad       # output-side (joint) angle q
