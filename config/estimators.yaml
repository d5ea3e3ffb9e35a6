# The two estimators (paper section IV-A..IV-C), src/edtsc_estimators. Each keeps its own nominal copy of the
# vehicle and motor values it models (the estimator's belief about the car, which need not equal the plant's):
# a source "= vehicle.mass nominal" names the plant key it mirrors.
torque_observer:
  # Reaction-torque disturbance observer, per rear motor (eqs 5, 11-15)
  q_filter_cutoff: {value: 100.0, unit: rad/s, source: "Paper gap: omega_c of eq. 12 not given. 100 rad/s (16 Hz, 10 ms): above the traction dynamics the slip controller acts on (a few Hz) and the motor's 10.9 ms L/R, below the 100 Hz Nyquist limit of the 5 ms step (omega_c T = 0.5, 1.6 % Tustin warping); the speed-noise gain J_n omega_c is 2.7 N m per rad/s"}
  nominal_inertia: {value: 0.026975, unit: kg m^2, source: "J_n = motor.rotor_inertia + motor.gear_ratio^2 * vehicle.wheel_inertia = 1.26e-2 + 0.0625 * 0.23 (eq. 3 erratum, project decision in config/motor.yaml)"}
  nominal_torque_constant: {value: 0.5, unit: N m/A, source: "K_tn = motor.torque_constant nominal (Table III)"}
  nominal_viscous_friction: {value: 0.01, unit: N m s/rad, source: "K_fn = motor.viscous_friction nominal (Table III)"}
  nominal_coulomb_friction: {value: 0.15, unit: N m, source: "F_c of eq. 15 = motor.coulomb_friction nominal (project value; paper gap)"}
  coulomb_speed_band: {value: 2.0, unit: rad/s, source: "omega_eps of F_c tanh(omega_m / omega_eps): sign(omega_m) regularised as the plant does (= motor.coulomb_friction_smoothing_speed); below 0.12 m/s at the wheel the friction is static and of unknown value anyway"}
  gear_ratio: {value: 0.25, unit: "-", source: "G = motor.gear_ratio nominal (omega_wheel = G omega_m)"}
  wheel_radius: {value: 0.23, unit: m, source: "r = vehicle.wheel_diameter / 2 nominal (Table III, d = 0.46 m)"}
  # Longitudinal model, eq. 16, and its driving resistance
  vehicle_mass: {value: 260.0, unit: kg, source: "M = vehicle.mass nominal (Table III)"}
  front_wheel_inertia: {value: 0.23, unit: kg m^2, source: "= vehicle.wheel_inertia nominal (Table III): the two free-rolling front wheels add 2 J_w / r^2 = 8.7 kg to the translating mass"}
  air_density: {value: 1.2, unit: kg/m^3, source: "dry air at 20 degC, 1013 hPa (the estimator's nominal; the plant's aero.air_density is the 15 degC ISA value 1.225, a realistic 2 % mismatch)"}
  drag_area: {value: 1.0, unit: m^2, source: "C_d A = aero.drag_area nominal (FS car with a modest wing package)"}
  rolling_resistance_coefficient: {value: 0.015, unit: "-", source: "f_r = tyre.rolling_resistance_coefficient nominal (racing slicks on asphalt 0.010-0.020)"}
  gravity: {value: 9.80665, unit: m/s^2, source: "standard gravity (ISO 80000-3)"}
  resistance_speed_band: {value: 0.23, unit: m/s, source: "tanh regularisation of sign(V) in the rolling resistance; = tyre.rolling_resistance_smoothing_speed (1 rad/s) times r"}
  track_width: {value: 1.2, unit: m, source: "t = vehicle.track_width nominal (Table III, w): rear wheel ground speeds V -/+ gamma t / 2"}
  wheelbase: {value: 1.53, unit: m, source: "L = vehicle.cg_to_front_axle + vehicle.cg_to_rear_axle nominal (0.83 + 0.70, Table III): front-axle kinematic correction of the wheel speed in a turn"}
  # Vehicle-speed fusion toward the free-rolling front wheels (beyond the paper)
  speed_observer_bandwidth: {value: 2.0, unit: rad/s, source: "omega_v, double pole of the speed/bias observer (0.3 Hz): above it the speed follows the reaction-torque model of eq. 16, below it the front wheels; the front-wheel encoder noise is filtered to < 1 mm/s while a 0.1 m/s^2 model error settles into the bias state within ~3 s"}
  front_mismatch_limit: {value: 0.5, unit: m/s, source: "gate: the two front wheels normally differ by gamma t (1 - cos delta) < 0.1 m/s after removing the yaw-rate term gamma t; 0.5 m/s (2 % at 25 m/s) of unexplained difference means one front wheel is not rolling free (lifted, locked, sensor fault) and the fusion pauses"}
  max_speed: {value: 100.0, unit: m/s, source: "bound of the integrated speed state: over twice the 43 m/s the motors can reach at the supply limit (config/motor.yaml), so it never binds on a real run but stops a wind-up under inconsistent sensor faults"}
  max_acceleration_bias: {value: 5.0, unit: m/s^2, source: "bound of the speed observer's bias state: half a g of model error is already far beyond any mass, drag or cornering-drag mismatch of this car"}
  front_wheel_dead_band: {value: 0.3, unit: m/s, source: "the wheel-speed encoders report 0 below 1.3 rad/s (sensors.wheel_speed_min: 48 teeth, 100 ms edge time-out) = 0.3 m/s at r = 0.23 m: a zero reading means 0 <= v < 0.3 m/s, not v = 0"}
  slip_speed_floor: {value: 0.03, unit: m/s, source: "denominator floor of eq. 19 near standstill, where both speeds vanish: the plant's ground truth uses 0.01 m/s; 0.03 m/s bounds the standstill reading to the motor-speed noise (0.02 rad/s = 1.2 mm/s at the wheel) / 0.03 = 0.04 of slip while a launch from rest is followed from its first 50 ms (on the track scenario 0.1 m/s gave a slip RMS error of 0.010, 0.03 m/s 0.006)"}
lateral_estimator:
  # Nominal vehicle of the bicycle model (eqs 21-23)
  vehicle_mass: {value: 260.0, unit: kg, source: "M = vehicle.mass nominal (Table III)"}
  yaw_inertia: {value: 60.0, unit: kg m^2, source: "I = vehicle.yaw_inertia nominal (Table III, I_z)"}
  cg_to_front_axle: {value: 0.83, unit: m, source: "l_f = vehicle.cg_to_front_axle nominal (Table III)"}
  cg_to_rear_axle: {value: 0.70, unit: m, source: "l_r = vehicle.cg_to_rear_axle nominal (Table III)"}
  track_width: {value: 1.2, unit: m, source: "t = vehicle.track_width nominal (Table III, w): N_z = (t/2)(F_RR - F_RL)"}
  wheel_radius: {value: 0.23, unit: m, source: "r = vehicle.wheel_diameter / 2 nominal (Table III)"}
  torque_constant: {value: 0.5, unit: N m/A, source: "K_t = motor.torque_constant nominal (Table III): drive force K_t I / (G r) for N_z"}
  gear_ratio: {value: 0.25, unit: "-", source: "G = motor.gear_ratio nominal"}
  cg_height: {value: 0.30, unit: m, source: "h = vehicle.cg_height nominal: the axle loads, and with them the stiffnesses, shift by M h a_x / L under braking and traction"}
  air_density: {value: 1.2, unit: kg/m^3, source: "dry air at 20 degC (the estimator's nominal; aero.air_density is 1.225)"}
  downforce_area: {value: 2.0, unit: m^2, source: "C_l A = aero.downforce_area nominal: 37 % more load, hence stiffness, at 100 km/h than at rest"}
  front_downforce_share: {value: 0.45, unit: "-", source: "= aero.front_downforce_share nominal (aero balance)"}
  drag_area: {value: 1.0, unit: m^2, source: "C_d A = aero.drag_area nominal: the longitudinal load transfer follows the tyres' force M a_x + F_drag (drag at CG height, config/aero.yaml), not M a_x alone; at 100 km/h the difference is 93 N (6 %) on each axle"}
  gravity: {value: 9.80665, unit: m/s^2, source: "standard gravity (ISO 80000-3)"}
  relaxation_length: {value: 0.25, unit: m, source: "sigma_y = tyre.lateral_relaxation_length nominal: a tyre builds its lateral force over this rolled distance, a first-order lag sigma / v (31 ms at 8 m/s) that the bicycle model's instantaneous forces lack; the RLS regressor gets the same lag as the measured forces, so a fast turn-in does not read as a soft tyre. 0 turns it off"}
  steering_delay_steps: {value: 1, unit: "-", source: "the driver's steering command of step k is the road-wheel angle applied from t_k on (docs/ARCHITECTURE.md: the plant holds it over [t_k, t_k+1)), so the measurements of step k answer to the command of step k-1"}
  offset_time_constant: {value: 0.5, unit: s, source: "zero-offset learning of the gyro and the lateral accelerometer while driving straight (standard yaw-rate-sensor offset compensation of an ESC): learning starts after 0.5 s of straight running and follows with a 0.5 s filter, so the 2 s run-up of a lane change settles it to 95 %; the 0.003 rad/s gyro noise averages down to 2e-4 rad/s"}
  straight_steering_angle: {value: 0.005, unit: rad, source: "|delta| <= 0.005 rad (0.3 deg road-wheel) counts as straight: at 10 m/s the steady yaw rate it could cause is 0.03 rad/s; path-keeping corrections average out over the 0.5 s window"}
  straight_yaw_rate: {value: 0.01, unit: rad/s, source: "|F[gamma - offset]| <= 0.01 rad/s counts as straight (filtered by F(s), whose 20 rad/s leave 0.0007 rad/s of the 0.003 rad/s gyro noise): a path correction turning the car at more than 0.6 deg/s is not a straight"}
  straight_lateral_acceleration: {value: 0.3, unit: m/s^2, source: "|F[a_y - offset]| <= 0.3 m/s^2 (0.03 g) counts as straight"}
  # RLS cornering-stiffness estimator (eqs 26-33)
  regressor_filter_cutoff: {value: 20.0, unit: rad/s, source: "Paper gap: the cut-off of eq. 30's F(s) is not given (the paper reuses the symbol omega_c). 20 rad/s (3.2 Hz): passes the steering content of a double lane change (0.3-1 Hz) and of a slalom, turns the gyro noise into < 0.1 rad/s^2 of yaw-acceleration noise"}
  forgetting_factor: {value: 0.995, unit: "-", source: "Beyond the paper (it has none): memory T / (1 - rho) = 1 s of excited data at 200 Hz, so after a mu step the old data weigh e^-2 = 14 % after 2 s of excitation; forgetting only runs while the gate is open"}
  measurement_variance_front: {value: 2500.0, unit: N^2, source: "Paper gap: R of eq. 32 is not given. R[0,0]: (50 N)^2 on the front axle force, from the a_y noise (0.1 m/s^2 x M l_r / L = 12 N) plus the filtered yaw-acceleration noise and the unmodelled roll / load-transfer effects"}
  measurement_variance_rear: {value: 2500.0, unit: N^2, source: "R[1,1]: (50 N)^2 on the rear axle force, as the front"}
  initial_stiffness_front: {value: 13000.0, unit: N/rad, source: "Paper gap: theta(0) is not given. C_f(0) per tyre at static load (the RLS estimates the stiffness at static load; the output scales it by the current axle load): the tyre data's B_y C_y mu Fz on a dry road (22.3 /rad x 583 N, see tyre.front.lateral_peak_slip_angle), what a production estimator starts from"}
  initial_stiffness_rear: {value: 21000.0, unit: N/rad, source: "C_r(0) per tyre at static load: B_y C_y mu Fz, dry (30.6 /rad x 692 N)"}
  initial_variance: {value: 2.5e+7, unit: (N/rad)^2, source: "Paper gap: Gamma(0) is not given. Gamma(0) = (5000 N/rad)^2: the uncertainty of the starting value (road and load unknown, about +-40 %)"}
  variance_min: {value: 4.0e+4, unit: (N/rad)^2, source: "Gamma floor (200 N/rad)^2: the gain never drops below what tracks a 10 %/s stiffness change (load transfer, mu) at typical excitation; the covariance never freezes"}
  variance_max: {value: 1.0e+8, unit: (N/rad)^2, source: "Gamma cap (10000 N/rad)^2: the covariance never blows up through forgetting, so the first excited sample after a straight moves theta by at most what it supports"}
  stiffness_min: {value: 2000.0, unit: N/rad, source: "projection floor per tyre: B_y C_y mu Fz at mu = 0.15 (ice) on a lightly loaded front tyre; also keeps the observer's model (and K) well defined"}
  stiffness_max: {value: 60000.0, unit: N/rad, source: "projection cap per tyre: 30.6 /rad at mu = 1.2 on a rear tyre carrying 1600 N (downforce plus load transfer)"}
  excitation_lateral_acceleration: {value: 1.0, unit: m/s^2, source: "gate: |F[a_y]| >= 1 m/s^2 (0.1 g); below it the axle forces are within ~2.5 x their noise and a straight carries no information"}
  excitation_yaw_acceleration: {value: 0.3, unit: rad/s^2, source: "gate: |F[dgamma/dt]| >= 0.3 rad/s^2 (18 N m of yaw moment). In steady cornering the axle forces keep a fixed ratio and the front/rear split of the stiffness is not identifiable (only the understeer gradient is): updating there lets model error drift the estimates along that unobservable direction, so the RLS learns from transients (the filtered gyro noise is < 0.02 rad/s^2)"}
  excitation_slip_angle: {value: 0.004, unit: rad, source: "gate: |xi| / 2 >= 0.004 rad (0.23 deg) per axle: below it the regressor is buried in the body-slip estimate's error"}
  linear_slip_angle: {value: 0.015, unit: rad, source: "gate: |F[Y_axle]| / (2 C) <= 0.015 rad per axle, the linear tyre region: with the plant's MF shape (B_y C_y 21.8 front, 29.9 rear) the secant stiffness at 0.015 rad is 96 % (front), 93 % (rear) of the linear one; beyond it a linear-tyre regression would read the secant, not C"}
  linear_slip_ratio: {value: 0.01, unit: "-", source: "gate for the driven rear axle: |lambda| <= 0.01 at both rear wheels. Under combined slip the lateral stiffness drops (with the plant's normalised-slip MF, a slip ratio lambda acts like a slip angle (lambda / lambda*) alpha*: at 0.01 the rear stiffness is 2.5 % low, at 0.02 already 10 %)"}
  min_speed: {value: 3.0, unit: m/s, source: "v guard: below 3 m/s the bicycle model's 1/v terms dominate and tyre forces are small: no RLS update, kinematic body slip"}
  # Adaptive body-slip observer (eqs 34-41)
  observer_pole_slip: {value: -5.0, unit: 1/s, source: "Paper gap: the assigned poles of eq. 41 are not given. lambda_1 (eq. 41 replacement): the crossover of the complementary filter between the tyre model (below) and the model-free kinematics dbeta/dt = a_y/v - gamma (above). 5 1/s (0.8 Hz) keeps the lane-change transients on the kinematic side, which does not depend on the stiffness estimate and so gives the RLS regressor information the model alone cannot (a faster pole, -8 or -20 1/s, slowed the stiffness convergence on dlc100 to 12-17 % error 2 s into the manoeuvre; -3 1/s let sensor offsets through: 11 %). The offset-compensated gyro keeps the kinematic drift below 0.01 deg"}
  observer_pole_yaw_rate: {value: -50.0, unit: 1/s, source: "Paper gap (not given). lambda_2: the yaw rate is measured directly, so its error pole is fast (8 Hz), 0.25 per step of the 5 ms discretisation"}
  # Road-friction EKF with the nominal tyre shape (friction.py; beyond the paper: in steady cornering beyond the
  # linear tyre region the RLS cannot learn, the nominal MF shape scaled by mu can, see friction.py)
  tyre_front_lateral_peak_slip_angle: {value: 0.15, unit: rad, source: "= tyre.front.lateral_peak_slip_angle nominal (8.6 deg): with C and E it fixes the nominal front MF shape, B = u* / tan(alpha*) = 16.2 /rad, B C = 21.8 /rad"}
  tyre_front_lateral_shape: {value: 1.35, unit: "-", source: "= tyre.front.lateral_shape nominal (C_y)"}
  tyre_front_lateral_curvature: {value: 0.1, unit: "-", source: "= tyre.front.lateral_curvature nominal (E_y)"}
  tyre_rear_lateral_peak_slip_angle: {value: 0.11, unit: rad, source: "= tyre.rear.lateral_peak_slip_angle nominal (6.3 deg): B C = 29.9 /rad; the front/rear shape difference is what makes mu and the body slip separable in steady cornering"}
  tyre_rear_lateral_shape: {value: 1.35, unit: "-", source: "= tyre.rear.lateral_shape nominal (C_y)"}
  tyre_rear_lateral_curvature: {value: 0.1, unit: "-", source: "= tyre.rear.lateral_curvature nominal (E_y)"}
  tyre_longitudinal_peak_slip: {value: 0.12, unit: "-", source: "= tyre.rear.longitudinal_peak_slip nominal (kappa*): the normalised combined slip s_x = kappa / kappa* of the driven rear wheels; the open-loop inner rear wheel spins at 3-4 % in a turn, which takes ~20 % off its lateral force at 70 % of the grip"}
  initial_friction: {value: 1.0, unit: "-", source: "mu(0): the tyre data are normalised to the dry road (road.mu = 1.0 nominal dry), the same assumption as initial_stiffness_front/rear"}
  friction_initial_variance: {value: 0.09, unit: "-", source: "P_mu(0) = 0.3^2: dry to wet (1.0 to 0.5-0.7) is within 2 sigma; also the cap of P_mu, so a long straight forgets at most back to this"}
  friction_min: {value: 0.15, unit: "-", source: "projection floor of mu: ice (the same figure as stiffness_min)"}
  friction_max: {value: 1.2, unit: "-", source: "projection cap of mu: a warm slick on a grippy surface (the same figure as stiffness_max)"}
  friction_random_walk: {value: 0.5, unit: "1/s^0.5", source: "sqrt(q_mu), the random walk of mu in the EKF: 0.5 per sqrt(s) lets a dry-to-wet step (0.5) through within ~1 s even at modest information, and sets the steady sigma_mu at the limit to 0.03-0.05 (mu_jump). Tuned on the plant's scenarios: 0.2 left sigma_mu low enough in the linear region for the friction path to take over from the RLS there (track: 97 % of samples within 10 %, max 22 %); 1.0 doubled the body-slip error on track (0.15 deg RMS)"}
  body_slip_random_walk: {value: 0.2, unit: "rad/s^0.5", source: "sqrt(q_beta) of the model body slip beta_m: 0.014 rad (0.8 deg) per 5 ms step, i.e. beta_m is re-fitted by the two force equations at every step and the kinematic prediction only bridges it; 0.05 or 1.0 changed the mu_jump and track figures by < 0.01 deg, < 0.5 %"}
  slip_angle_uncertainty: {value: 0.002, unit: rad, source: "errors in variables: the per-axle slip-angle error not explained by beta (steering angle, l gamma / v with gyro noise and offsets, relaxation-length and geometry mismatch), 0.11 deg; it adds (dF/dalpha)^2 sigma^2 to R, so a slip-angle-sensitive axle (linear region) carries little information on mu and a saturated one (dF/dalpha ~ 0) its full force information. 0 and 0.001 gave the same figures; 0.004 doubled the track body-slip error"}
  friction_authority_std: {value: 0.05, unit: "-", source: "hand-over to the friction path when sqrt(P_mu) <= 0.05 (and an axle is beyond linear_slip_angle): mu known to 0.05, i.e. the stiffness to 5 % of its dry value at 1 sigma, half the 10 % target. On the plant's scenarios sqrt(P_mu) is 0.067-0.11 in dry steady cornering at 0.4 g and 0.08+ on dlc100 (the linear region, where the RLS stays in charge), 0.03-0.05 at 80-100 % of the wet grip (mu_jump) and down to 0.03 on the dry skidpad; 0.1 let the friction path replace well-learnt RLS values on track (97 % within 10 %)"}
