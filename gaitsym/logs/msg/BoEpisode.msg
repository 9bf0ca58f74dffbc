# End of one human-in-the-loop Bayesian-optimisation episode (20 gait cycles).

int64 stamp_ns                # time the episode ended, integer nanoseconds
uint16 episode                # episode index (0-based)
bool initial                  # true for the predefined initial evaluations
bool converged                # stopping criterion satisfied after this episode
uint32 gait_cycle             # gait cycles completed when the episode ended
float64 k_theta               # evaluated gain K_theta
float64 k_varphi              # evaluated gain K_varphi
float64 objective             # measured objective O_AAN of this episode
float64 next_k_theta          # gain K_theta chosen for the next episode
float64 next_k_varphi         # gain K_varphi chosen for the next episode
float64 expected_improvement  # EI of the chosen next parameters (0 during initialisation)
float64 gp_sigma              # GP signal standard deviation sigma
float64 gp_sigma_noise        # GP noise standard deviation sigma_noise
float64 gp_length_scale_1     # GP length scale l_1 (K_theta)
float64 gp_length_scale_2     # GP length scale l_2 (K_varphi)
