# Driver model (src/edtsc_plant/edtsc_plant/driver.py): preview path follower with an online-adapted understeer
# gradient and a speed PI giving the pedal. Paper gap: section V-A names "an adaptive driver model" without
# equations or values; every value below is engineering judgement, stated.
driver:
  preview_time: {value: 0.5, unit: s, source: "preview time of human driver models is 0.5-1.5 s (MacAdam 1981; Guo and Guan 1993); with the curvature feed-forward below, the preview only carries the error feedback, and 0.5 s keeps it damped from 7 to 28 m/s while holding the 40 km/h lane change within its cones (tuned on the plant: lateral error max 0.18 m at 40 km/h, 0.07 m at 100 km/h)"}
  preview_distance_min: {value: 3.0, unit: m, source: "at low speed (launch, 7 m hairpin) the preview shrinks to about twice the wheelbase, not to zero"}
  preview_distance_max: {value: 30.0, unit: m, source: "0.8 s at 100 km/h is 22 m; 30 m caps it with margin"}
  feedforward_time: {value: 0.15, unit: s, source: "the curvature feed-forward reads the path v T_ff ahead to cover the lags between steering demand and path curvature: neuromuscular 0.1 s plus the car's yaw/lateral response, about 0.15 s for a FS car"}
  feedforward_adaptation: {value: fixed, unit: "-", source: "fixed: the lead is feedforward_time for the whole run (the project's driver until 2026-12-17, every baseline measured with it); adaptive: the driver learns the lag from its curvature demand to the CG's path curvature online and reads the path that far ahead (driver_lead.py, docs/CONTROL_DESIGN.md section 11). Paper gap: section V-A's 'adaptive driver model' gives no equations"}
  feedforward_min_lag: {value: -0.1, unit: s, source: "the earliest lag searched: at 40 km/h the CG's path curvature answers the steering at once (the front tyres' lateral force is a direct feed-through to the lateral acceleration), and in closed loop the correlation peak of the rates sits up to 0.03 s before the steering (measured, section 11); -0.1 s leaves the peak inside the window"}
  feedforward_max_lag: {value: 0.3, unit: s, source: "the latest lag searched: the plant's yaw and lateral responses are below 0.1 s (CONTROL_DESIGN section 2); 0.3 s with margin, 81 lags of 5 ms with the earliest"}
  feedforward_lag_memory: {value: 2.0, unit: s, source: "exponential memory of the cross-correlation: one lane change (1.2-3.5 s at 100 and 40 km/h) fills it, so the lag of the car as it is now, not of the last lap, is estimated"}
  feedforward_lead_offset: {value: 0.0, unit: s, source: "T_0, the fixed part added to the estimated lag: 0, the theory's value for a pure delay (reading the path exactly the lag ahead cancels it)"}
  feedforward_time_min: {value: 0.02, unit: s, source: "lower clip of the adapted lead: a driver always anticipates a little (4 control steps)"}
  feedforward_time_max: {value: 0.3, unit: s, source: "upper clip of the adapted lead: twice the fixed 0.15 s, the largest lag searched"}
  feedforward_min_excitation: {value: 0.01, unit: rad/s, source: "RMS steering rate over the memory below which the lag is not estimated: a lane change steers at 0.1-0.5 rad/s, corrections on a straight at below 0.002 rad/s"}
  feedforward_min_correlation: {value: 0.5, unit: "-", source: "normalised correlation the peak must reach: the car's curvature changes follow the demand's, not a slide's or the feedback's own"}
  feedforward_adaptation_time_constant: {value: 0.2, unit: s, source: "tau_T: the lead follows its estimate within a fraction of a lane change, smoothly enough that the feed-forward's look-ahead point does not jump"}
  feedforward_retime_curvature: {value: 0.001, unit: 1/m, source: "kappa_tol: the lead is re-timed only where the path's curvature varies by less than 0.001 1/m (a 1 km radius) over the read points v [T_min, T_max] ahead, i.e. on straights and steady arcs, so that re-timing never moves the feed-forward (a driver re-times between manoeuvres, not inside one)"}
  understeer_gradient: {value: 0.00127, unit: rad s^2/m, source: "the driver's initial internal model: the plant's linear understeer gradient (1/(B C)_f - 1/(B C)_r) / (mu g) = (1/21.8 - 1/29.9) / 9.81 from tyre.yaml (0.71 deg/g); adapted online from there"}
  understeer_gradient_min: {value: -0.003, unit: rad s^2/m, source: "adaptation bound: a mildly oversteering car"}
  understeer_gradient_max: {value: 0.02, unit: rad s^2/m, source: "adaptation bound: strong understeer (11 deg/g, a low-mu road); keeps the internal model sane near the limit"}
  adaptation_time_constant: {value: 2.0, unit: s, source: "slow against the 0.1-0.5 s vehicle transients, fast against a 20 s run: a human adapts within a few corners"}
  adaptation_min_speed: {value: 4.0, unit: m/s, source: "below it the steady-state relation kappa = gamma / v is dominated by kinematics and noise"}
  adaptation_min_curvature: {value: 0.01, unit: 1/m, source: "only while cornering (R < 100 m): on straights delta / kappa is ill-conditioned"}
  adaptation_max_lateral_acceleration: {value: 8.0, unit: m/s^2, source: "up to 0.8 g: the driver also learns the car's effective (non-linear) steady-state steering gain near the limit, as on a skidpad; transients are kept out by the steering-rate gate, and the gradient stays within its bounds"}
  adaptation_max_steering_rate: {value: 0.05, unit: rad/s, source: "quasi-steady gate: 0.05 rad/s is slower than any manoeuvre transient"}
  steering_time_constant: {value: 0.1, unit: s, source: "neuromuscular lag of the driver's arms, 0.1 s (McRuer crossover-model literature, 0.1-0.2 s)"}
  max_steering_angle: {value: 0.45, unit: rad, source: "FS road-wheel lock about 25-28 deg"}
  max_steering_rate: {value: 3.0, unit: rad/s, source: "about 800 deg/s at the handwheel with a 4.5:1 ratio, the upper end of a human's steering rate in an emergency manoeuvre"}
  max_front_slip_angle: {value: 0.12, unit: rad, source: "a skilled driver does not steer the front tyres past their grip: the front slip angle is kept within 0.12 rad (98 % of the front's peak force, which it reaches at 0.15 rad, tyre.yaml), where the steering goes light as the aligning torque falls"}
  low_speed: {value: 1.0, unit: m/s, source: "below 1 m/s the body slip angle atan(vy/vx) is ill-defined: the driver aims with the yaw angle"}
  max_course_slip: {value: 0.06, unit: rad, source: "the aim follows the velocity direction for the body slip of steady cornering (up to 3.4 deg: the plant shows 1-4 deg at 0.7 g), beyond it by where the car points: a driver counter-steers a slide instead of chasing the sliding velocity"}
  speed_kp: {value: 0.25, unit: s/m, source: "1 m/s error asks a quarter pedal (1.1 kN at the wheels, 4 m/s^2): speed loop about 0.25 s, slower than the 11 ms motor current loop"}
  speed_ki: {value: 0.15, unit: 1/m, source: "integral time kp/ki = 1.7 s: removes the drag offset within the run-up of a lane change"}
  max_current: {value: 250.0, unit: A, source: "pedal full scale I_max (decided for the project): 125 N m at the motor with K_t 0.5 N m/A, 500 N m at the wheel with G = 0.25"}
