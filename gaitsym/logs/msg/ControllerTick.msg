# One tick of the assist-as-needed controller (250 Hz): which samples it consumed and
# every output it computed. Replay feeds exactly imu_seq / enc_seq and compares the outputs.

int64 stamp_ns            # tick time, integer nanoseconds
uint64 tick               # tick counter since the start of the session
uint32 imu_seq            # HipAngles.seq consumed by this tick
uint32 enc_seq            # SeaState.seq consumed by this tick

float64 phi_left          # adaptive-oscillator gait phase, left, in [0, 1)
float64 phi_right         # adaptive-oscillator gait phase, right, in [0, 1)
float64 varphi_left       # synchronised (corrected) gait phase, left, in [0, 1)
float64 varphi_right      # synchronised (corrected) gait phase, right, in [0, 1)
float64 omega_left_rad_s  # oscillator frequency, left
float64 omega_right_rad_s # oscillator frequency, right
float64 delta_phi_left    # phase synchronisation error, left
float64 delta_phi_right   # phase synchronisation error, right
float64 e_theta_fle_deg   # spatial symmetry error at peak hip flexion
float64 e_varphi_fle      # temporal symmetry error at peak hip flexion (phase units)
float64 e_theta_ex_deg    # spatial symmetry error at peak hip extension
float64 e_varphi_ex       # temporal symmetry error at peak hip extension (phase units)
float64 f_mag_nm          # assistive torque magnitude of the current gait cycle
float64 varphi_start      # phase at which the assistance of the current cycle starts
float64 tau_d_nm          # desired assistive torque
float64 tau_m_nm          # motor torque command
float64 alpha_rad         # SEA deflection
float64 k_theta           # current gain K_theta
float64 k_varphi          # current gain K_varphi

uint32 gait_cycle         # gait cycles completed since the start of the session
uint16 episode            # optimisation episode index
uint16 flags              # bit field, meanings defined by gaitsym.hardware
uint8 mode                # controller mode index: 0 zero-impedance, 1 fixed, 2 hil (gaitsym.control.controller.MODES)
