# Output of the RLS cornering-stiffness estimator (eqs 26-33) and adaptive body-slip observer (eqs 34-41).
# Topic /estimation/lateral, 200 Hz.
std_msgs/Header header                  # stamp: sim time of the measurements it was computed from
float64 body_slip_angle                 # [rad] beta = atan(v_y/v_x), positive = velocity points left of x
float64 yaw_rate                        # [rad/s] observer's yaw-rate estimate, counter-clockwise positive
float64 cornering_stiffness_front       # [N/rad] C_f per tyre, as in the paper's eqs 21-25
float64 cornering_stiffness_rear        # [N/rad] C_r per tyre
float64 cornering_stiffness_front_variance  # [(N/rad)^2] RLS covariance Gamma[0,0]
float64 cornering_stiffness_rear_variance   # [(N/rad)^2] RLS covariance Gamma[1,1]
float64 road_friction                   # [-] mu of the road-friction EKF (friction.py; beyond the paper), 1 = the tyre data's dry road
float64 road_friction_variance          # [-] its variance P_mu: near its initial 0.09 while the tyres run linear (mu unobservable there)
bool rls_updated                        # true when this step's RLS update ran (excitation gate open)
bool valid                              # false while an input was non-finite and the last good estimate is held
float64 yaw_rate_offset                 # [rad/s] learnt gyro zero offset b_gamma (offsets.py; beyond the paper): the CG yaw rate is the IMU reading minus it
